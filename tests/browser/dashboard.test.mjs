// The dashboard in a real browser: Debian's chromium, headless, driven by playwright-core. The
// daemon runs on a loopback port with a stub board; while a run streams, the page must have
// plotted frames it received over the WebSocket, and once the run is over the runs list must show
// it completed without a reload. A screenshot is saved (STEREOHIL_ARTIFACTS or the temp dir).
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { spawn } from 'node:child_process';
import { mkdtempSync, rmSync, readFileSync, existsSync, mkdirSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join, dirname } from 'node:path';
import { fileURLToPath } from 'node:url';
import { createRequire } from 'node:module';

const here = dirname(fileURLToPath(import.meta.url));
const root = join(here, '..', '..');
const require = createRequire(import.meta.url);
const BIN = process.env.STEREOHIL_BIN;
const STUB = process.env.STEREOHIL_STUB;
const CHROMIUM = process.env.CHROMIUM || '/usr/bin/chromium';

function startDaemon(dbPath) {
  const child = spawn(BIN, ['--db', dbPath, 'serve', '--listen', '127.0.0.1:0'], {
    env: { ...process.env, STEREOHIL_STUB: STUB }, stdio: ['ignore', 'ignore', 'pipe'],
  });
  let err = '';
  return new Promise((resolve, reject) => {
    const timer = setTimeout(() => reject(new Error(`the daemon did not start: ${err}`)), 20000);
    child.stderr.on('data', (d) => {
      err += d;
      const m = /listening on (http:\/\/[0-9.]+:[0-9]+)/.exec(err);
      if (m) { clearTimeout(timer); resolve({ child, url: m[1], log: () => err }); }
    });
    child.on('exit', (code) => reject(new Error(`the daemon exited (${code}): ${err}`)));
  });
}

test('the vendored uPlot is the npm package, unchanged', () => {
  const pkg = dirname(require.resolve('uplot/package.json'));
  for (const f of ['dist/uPlot.esm.js', 'dist/uPlot.min.css', 'LICENSE']) {
    const vendored = join(root, 'harness', 'serve', 'web', 'vendor', 'uplot', f.replace('dist/', ''));
    assert.ok(readFileSync(vendored).equals(readFileSync(join(pkg, f))), `${vendored} differs from uplot's ${f}`);
  }
});

test('the dashboard follows a live run to its end', { timeout: 120000 }, async () => {
  assert.ok(BIN && existsSync(BIN), 'STEREOHIL_BIN must name the stereohil binary');
  assert.ok(existsSync(CHROMIUM), `${CHROMIUM} is missing: run scripts/setup.sh (Debian chromium)`);
  let chromium;
  try {
    ({ chromium } = await import('playwright-core'));
  } catch (e) {
    assert.fail('playwright-core is missing: run scripts/setup.sh (npm install in tests/)');
  }
  const work = mkdtempSync(join(tmpdir(), 'stereohil-dashboard-'));
  const daemon = await startDaemon(join(work, 'runs.db'));
  let context;
  try {
    context = await chromium.launchPersistentContext(join(work, 'profile'), {
      executablePath: CHROMIUM,
      headless: true,
      args: ['--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run', '--disable-background-networking',
             '--disable-component-update', '--disable-sync'],
      viewport: { width: 1400, height: 1000 },
    });
    const page = context.pages()[0] || await context.newPage();
    const errors = [];
    page.on('pageerror', (e) => errors.push(String(e)));
    // The live image is polled every 250 ms while the run streams; a poll still in flight when the
    // job ends gets the API's documented 404 (openapi.yaml: "the job is not queued or running"),
    // which Chromium logs as a console error. Those are counted apart; anything else is an error.
    const endOfRunImagePolls = [];
    page.on('console', (m) => {
      if (m.type() !== 'error') return;
      const at = (m.location() && m.location().url) || '';
      if (/\/api\/jobs\/[0-9]+\/image$/.test(at) && m.text().includes('404')) endOfRunImagePolls.push(at);
      else errors.push(m.text());
    });
    // The page is open before the job exists: it must notice the job and follow it by itself.
    await page.goto(daemon.url);
    await page.waitForFunction(() => document.getElementById('conn').textContent === 'live', null, { timeout: 30000 });

    // 520 frames at 26 Hz: twenty seconds of a run to watch, so that a machine loaded by other tests
    // (ten seconds were once not enough) still finds the run streaming when the chart has filled.
    const frames = 520;
    const res = await fetch(`${daemon.url}/api/jobs`, {
      method: 'POST', headers: { 'Content-Type': 'application/json' },
      body: JSON.stringify({ source: `recording:${join(root, 'recordings', 'aloe-pan')}`, frames, rate: '26', label: 'browser' }),
    });
    const body = await res.text();
    assert.equal(res.status, 201, body);
    const { id } = JSON.parse(body);

    // While the run streams: frames arrived over the WebSocket and are in the latency chart.
    await page.waitForFunction(() => window.stereohil && window.stereohil.charts.latency &&
      window.stereohil.charts.latency.data[0].length >= 10, null, { timeout: 30000 });
    assert.equal(await page.evaluate(() => window.stereohil.selectedJob), id);
    assert.equal(await page.evaluate(() => window.stereohil.replay), false, 'frames came live, not from the store');
    const job = await (await fetch(`${daemon.url}/api/jobs/${id}`)).json();
    assert.equal(job.status, 'running', 'the chart filled while the run was still streaming');
    const midRun = await page.evaluate(() => window.stereohil.framesReceived);
    assert.ok(midRun > 0 && midRun < frames, `frames received mid-run: ${midRun}`);

    // The end: the runs list says completed (no reload), and the chart holds every frame.
    await page.waitForSelector(`tr[data-job="${id}"][data-status="completed"]`, { timeout: 60000 });
    await page.waitForFunction((n) => window.stereohil.charts.latency.data[0].length === n, frames, { timeout: 10000 });
    assert.equal(await page.evaluate(() => window.stereohil.lastStatus), 'completed');
    assert.equal(await page.textContent(`tr[data-job="${id}"] td.status`), 'completed');
    // The counter is written by the throttled redraw (250 ms), the chart's arrays grow with every
    // frame: wait for the last redraw rather than read the counter the moment the arrays are full.
    await page.waitForFunction((n) => document.getElementById('live-frames').textContent === String(n), frames,
                               { timeout: 10000 });
    assert.equal(await page.textContent('#live-frames'), String(frames));
    const stageSeries = await page.evaluate(() => window.stereohil.charts.stages.data[1].filter((v) => v > 0).length);
    assert.equal(stageSeries, frames, 'every frame has its stereo stage time');
    const frameInfo = await page.textContent('#frame-info');
    assert.match(frameInfo, /^frame [0-9]+:/, 'a live frame was drawn');

    const out = process.env.STEREOHIL_ARTIFACTS || tmpdir();
    mkdirSync(out, { recursive: true });
    const shot = join(out, 'dashboard.png');
    await page.screenshot({ path: shot, fullPage: true });
    console.log(`screenshot: ${shot}`);
    assert.deepEqual(errors, [], 'no script errors on the page');
    // At most the polls in flight as the run ended (one, or two when a poll outlasts the interval).
    assert.ok(endOfRunImagePolls.length <= 2, `image polls refused after the run ended: ${endOfRunImagePolls.join(', ')}`);
  } finally {
    if (context) await context.close();
    daemon.child.kill('SIGTERM');
    const code = await new Promise((r) => daemon.child.on('exit', r));
    rmSync(work, { recursive: true, force: true });
    assert.equal(code, 0, `the daemon exits 0 on SIGTERM: ${daemon.log()}`);
  }
});
