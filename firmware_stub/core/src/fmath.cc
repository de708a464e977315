#include "stereohil/core/fmath.h"

namespace stereohil::core {

float atan2_f(float y, float x) {
  const float ax = fabs_f(x);
  const float ay = fabs_f(y);
  if (ax == 0.0f && ay == 0.0f) return 0.0f;
  const bool swap = ay > ax;
  const float t = swap ? ax / ay : ay / ax;  // in [0, 1]
  const float s = t * t;
  // Minimax fit of atan(t)/t in s = t^2 on [0, 1].
  float r = ((((((-0.0040540580f * s + 0.0218612288f) * s - 0.0559098861f) * s + 0.0964200441f) * s -
               0.1390853351f) * s + 0.1994653599f) * s - 0.3332985605f) * s + 0.9999993329f;
  r *= t;
  if (swap) r = 0.5f * kPi - r;
  if (x < 0.0f) r = kPi - r;
  return y < 0.0f ? -r : r;
}

void sincos_f(float a, float* s, float* c) {
  a = wrap_pi(a);
  // Fold into [-pi/2, pi/2] where the Taylor series to degree 11/12 is accurate to ~1e-7.
  float sign_c = 1.0f;
  if (a > 0.5f * kPi) {
    a = kPi - a;
    sign_c = -1.0f;
  } else if (a < -0.5f * kPi) {
    a = -kPi - a;
    sign_c = -1.0f;
  }
  const float a2 = a * a;
  const float sn = a * (1.0f + a2 * (-1.0f / 6 + a2 * (1.0f / 120 + a2 * (-1.0f / 5040 + a2 * (1.0f / 362880 + a2 * (-1.0f / 39916800))))));
  const float cs = 1.0f + a2 * (-0.5f + a2 * (1.0f / 24 + a2 * (-1.0f / 720 + a2 * (1.0f / 40320 + a2 * (-1.0f / 3628800 + a2 * (1.0f / 479001600))))));
  *s = sn;
  *c = sign_c * cs;
}

float wrap_pi(float a) {
  while (a > kPi) a -= 2.0f * kPi;
  while (a <= -kPi) a += 2.0f * kPi;
  return a;
}

}  // namespace stereohil::core
