#include "dlvins/io/image_io.h"

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <optional>
#include <vector>

#include <fmt/format.h>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "dlvins/core/error.h"
#include "dlvins/io/png_decoder.h"

namespace dlvins::io {

namespace {

// A decoded image (cv::IMREAD_UNCHANGED) as 8-bit grey: colour to luminance (BT.601), 16-bit
// scaled to 8; nullopt for any other pixel type.
std::optional<Image8U> grayOf(const cv::Mat& raw) {
  cv::Mat gray;
  if (raw.channels() == 3) {
    cv::cvtColor(raw, gray, cv::COLOR_BGR2GRAY);
  } else if (raw.channels() == 4) {
    cv::cvtColor(raw, gray, cv::COLOR_BGRA2GRAY);
  } else {
    gray = raw;
  }
  if (gray.depth() == CV_16U) gray.convertTo(gray, CV_8U, 1.0 / 256.0);
  if (gray.type() != CV_8UC1) return std::nullopt;
  Image8U out;
  out.width = gray.cols;
  out.height = gray.rows;
  out.channels = 1;
  out.pixels.resize(static_cast<std::size_t>(gray.cols) * gray.rows);
  for (int y = 0; y < gray.rows; ++y)
    std::copy_n(gray.ptr<std::uint8_t>(y), gray.cols, out.pixels.data() + static_cast<std::size_t>(y) * gray.cols);
  return out;
}

}  // namespace

Image8U readGrayImage(const std::filesystem::path& path) {
  // The file in one read into a buffer kept per thread (no page faults frame after frame), then
  // 8-bit grey PNGs through our decoder, anything else through OpenCV.
  thread_local std::vector<std::uint8_t> bytes;
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) {
    if (!std::filesystem::exists(path)) throw InputError("image file not found", {path.string(), 0, ""});
    throw InputError(fmt::format("cannot be read: {}", std::strerror(errno)), {path.string(), 0, ""});
  }
  std::fseek(f, 0, SEEK_END);
  const long length = std::ftell(f);
  std::fseek(f, 0, SEEK_SET);
  bytes.resize(length > 0 ? static_cast<std::size_t>(length) : 0);
  const std::size_t read = bytes.empty() ? 0 : std::fread(bytes.data(), 1, bytes.size(), f);
  std::fclose(f);
  if (length <= 0 || read != bytes.size()) throw InputError("not a decodable image (empty or unreadable)", {path.string(), 0, ""});
  try {
    if (auto png = decodeGray8Png(bytes.data(), bytes.size(), "image")) return std::move(*png);
  } catch (const InputError& e) {
    throw InputError(e.detail(), {path.string(), 0, ""});
  }
  cv::Mat raw;
  try {
    raw = cv::imdecode(cv::Mat(1, static_cast<int>(bytes.size()), CV_8UC1, bytes.data()), cv::IMREAD_UNCHANGED);
  } catch (const cv::Exception&) {
    raw.release();
  }
  if (raw.empty()) throw InputError("not a decodable image", {path.string(), 0, ""});
  std::optional<Image8U> gray = grayOf(raw);
  if (!gray) throw InputError("unsupported pixel type (expected 8- or 16-bit)", {path.string(), 0, ""});
  return std::move(*gray);
}

Image8U decodeGrayImage(const std::uint8_t* data, std::size_t size, const std::string& what) {
  if (size == 0) throw InputError(what + ": empty");
  if (auto png = decodeGray8Png(data, size, what)) return std::move(*png);
  cv::Mat raw;
  try {
    raw = cv::imdecode(cv::Mat(1, static_cast<int>(size), CV_8UC1, const_cast<std::uint8_t*>(data)), cv::IMREAD_UNCHANGED);
  } catch (const cv::Exception& e) {
    throw InputError(what + " does not decode: " + e.what());
  }
  if (raw.empty()) throw InputError(what + " does not decode");
  std::optional<Image8U> gray = grayOf(raw);
  if (!gray) throw InputError(what + ": unsupported pixel type (expected 8- or 16-bit)");
  return std::move(*gray);
}

void writePng(const Image8U& image, const std::filesystem::path& path) {
  const int type = image.channels == 3 ? CV_8UC3 : CV_8UC1;
  const cv::Mat view(image.height, image.width, type, const_cast<std::uint8_t*>(image.pixels.data()));
  bool ok = false;
  try {
    ok = cv::imwrite(path.string(), view);
  } catch (const cv::Exception& e) {
    throw InputError(std::string("cannot write image: ") + e.what(), {path.string(), 0, ""});
  }
  if (!ok) throw InputError("cannot write image", {path.string(), 0, ""});
}

}  // namespace dlvins::io
