// File I/O and PNG checks shared by the reader, the writer and the importers.
#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <fstream>

#include <opencv2/imgcodecs.hpp>

#include "internal.h"

namespace stereohil::recording::detail {

namespace fs = std::filesystem;

std::string shown(const fs::path& p) { return p.generic_string(); }

std::vector<uint8_t> read_file(const fs::path& path, const std::string& where,
                               const std::string& rel) {
  std::error_code ec;
  const auto st = fs::status(path, ec);
  if (ec || !fs::exists(st)) throw RecordingError(where + ": file not found: " + rel);
  if (!fs::is_regular_file(st)) throw RecordingError(where + ": not a regular file: " + rel);
  std::ifstream in(path, std::ios::binary);
  if (!in) throw RecordingError(where + ": cannot open: " + rel + ": " + std::strerror(errno));
  std::vector<uint8_t> bytes;
  in.seekg(0, std::ios::end);
  const auto size = in.tellg();
  in.seekg(0, std::ios::beg);
  if (size < 0) throw RecordingError(where + ": cannot read: " + rel);
  bytes.resize(static_cast<size_t>(size));
  if (!bytes.empty() && !in.read(reinterpret_cast<char*>(bytes.data()), size)) {
    throw RecordingError(where + ": cannot read: " + rel);
  }
  return bytes;
}

namespace {

void write_all(int fd, const uint8_t* data, size_t size, const fs::path& path) {
  while (size > 0) {
    const ssize_t n = ::write(fd, data, size);
    if (n < 0) {
      if (errno == EINTR) continue;
      const std::string why = std::strerror(errno);
      ::close(fd);
      throw RecordingError(shown(path) + ": write failed: " + why);
    }
    data += n;
    size -= static_cast<size_t>(n);
  }
}

int open_for_write(const fs::path& path) {
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) throw RecordingError(shown(path) + ": cannot create: " + std::strerror(errno));
  return fd;
}

void fsync_dir(const fs::path& dir) {
  const int fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) return;  // best effort: some filesystems refuse to open directories
  ::fsync(fd);
  ::close(fd);
}

}  // namespace

void write_file(const fs::path& path, std::span<const uint8_t> bytes) {
  const int fd = open_for_write(path);
  write_all(fd, bytes.data(), bytes.size(), path);
  if (::close(fd) != 0) throw RecordingError(shown(path) + ": close failed: " + std::strerror(errno));
}

void write_file_atomic(const fs::path& path, std::string_view text) {
  fs::path tmp = path;
  tmp += ".tmp";
  const int fd = open_for_write(tmp);
  write_all(fd, reinterpret_cast<const uint8_t*>(text.data()), text.size(), tmp);
  if (::fsync(fd) != 0) {
    const std::string why = std::strerror(errno);
    ::close(fd);
    throw RecordingError(shown(tmp) + ": fsync failed: " + why);
  }
  if (::close(fd) != 0) throw RecordingError(shown(tmp) + ": close failed: " + std::strerror(errno));
  if (::rename(tmp.c_str(), path.c_str()) != 0) {
    throw RecordingError(shown(path) + ": rename failed: " + std::strerror(errno));
  }
  fsync_dir(path.parent_path().empty() ? fs::path(".") : path.parent_path());
}

namespace {

constexpr uint8_t kPngSignature[8] = {0x89, 'P', 'N', 'G', 0x0D, 0x0A, 0x1A, 0x0A};

uint32_t be32(const uint8_t* p) {
  return (uint32_t{p[0]} << 24) | (uint32_t{p[1]} << 16) | (uint32_t{p[2]} << 8) | uint32_t{p[3]};
}

std::string colour_name(uint8_t colour_type) {
  switch (colour_type) {
    case 0: return "grayscale";
    case 2: return "RGB colour";
    case 3: return "palette colour";
    case 4: return "grayscale with alpha";
    case 6: return "RGBA colour";
    default: return "colour type " + std::to_string(colour_type);
  }
}

}  // namespace

cv::Mat decode_png_checked(std::span<const uint8_t> bytes, PixelKind kind, int width, int height,
                           const std::string& where, const std::string& rel) {
  const std::string at = where + ": " + rel + ": ";
  // Signature (8) + IHDR length (4) + "IHDR" (4) + 13 bytes of header data.
  if (bytes.size() < 8 + 8 + 13 || std::memcmp(bytes.data(), kPngSignature, 8) != 0) {
    throw RecordingError(at + "not a PNG file");
  }
  if (be32(bytes.data() + 8) != 13 || std::memcmp(bytes.data() + 12, "IHDR", 4) != 0) {
    throw RecordingError(at + "corrupt PNG (no IHDR header)");
  }
  const uint32_t w = be32(bytes.data() + 16);
  const uint32_t h = be32(bytes.data() + 20);
  const uint8_t depth = bytes[24];
  const uint8_t colour = bytes[25];
  const int want_depth = kind == PixelKind::kGray8 ? 8 : 16;
  if (colour != 0 || depth != want_depth) {
    throw RecordingError(at + "is " + std::to_string(depth) + "-bit " + colour_name(colour) +
                         ", expected " + std::to_string(want_depth) + "-bit grayscale");
  }
  if (w != static_cast<uint32_t>(width) || h != static_cast<uint32_t>(height)) {
    throw RecordingError(at + "size " + std::to_string(w) + "x" + std::to_string(h) + ", expected " +
                         std::to_string(width) + "x" + std::to_string(height) +
                         " (manifest width x height)");
  }
  const cv::Mat raw(1, static_cast<int>(bytes.size()), CV_8UC1, const_cast<uint8_t*>(bytes.data()));
  cv::Mat img;
  try {
    img = cv::imdecode(raw, cv::IMREAD_UNCHANGED);
  } catch (const cv::Exception&) {
    img.release();
  }
  const int want_type = kind == PixelKind::kGray8 ? CV_8UC1 : CV_16UC1;
  if (img.empty()) throw RecordingError(at + "cannot be decoded (truncated or corrupt PNG)");
  if (img.type() != want_type || img.cols != width || img.rows != height) {
    throw RecordingError(at + "decodes to an unexpected image type");
  }
  return img;
}

std::vector<uint8_t> encode_png(const cv::Mat& image) {
  std::vector<uint8_t> out;
  // Maximum zlib effort: the files are small and checked in, and the output is deterministic for
  // a given zlib.
  const std::vector<int> params = {cv::IMWRITE_PNG_COMPRESSION, 9};
  if (!cv::imencode(".png", image, out, params)) throw RecordingError("PNG encoding failed");
  return out;
}

}  // namespace stereohil::recording::detail
