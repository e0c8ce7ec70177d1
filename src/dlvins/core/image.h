#pragma once
/// \file
/// A plain 8-bit image buffer (no OpenCV type crosses module boundaries) and a lazily decoded image.

#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

namespace dlvins {

/// Row-major 8-bit image, `channels` interleaved, stride == width * channels.
struct Image8U {
  int width = 0;
  int height = 0;
  int channels = 1;
  std::vector<std::uint8_t> pixels;

  bool empty() const { return pixels.empty(); }
  std::uint8_t at(int x, int y, int c = 0) const {
    return pixels[(static_cast<std::size_t>(y) * width + x) * channels + c];
  }
};

/// An image decoded on first access, once, and shared by copies of the handle: from a file
/// (EuRoC folders), from bytes in memory (a bag's compressed message), or already decoded.
class LazyImage {
 public:
  using Decoder = std::function<Image8U(const std::filesystem::path&)>;

  LazyImage() = default;
  /// A file, decoded by `decoder(path)`.
  LazyImage(std::filesystem::path path, Decoder decoder);
  /// Any source: `decode()` makes the image; `label` names it in errors and logs.
  LazyImage(std::string label, std::function<Image8U()> decode);
  /// An image already in memory.
  explicit LazyImage(Image8U image);

  /// The file, or the label of an image that has none.
  const std::filesystem::path& path() const { return state_->path; }
  /// Decodes on the first call (thread-safe); throws what the decoder throws (and again on the
  /// next call: a failed decoding is retried).
  const Image8U& get() const;
  bool decoded() const;
  bool valid() const { return state_ != nullptr; }

 private:
  struct State {
    std::filesystem::path path;
    std::function<Image8U()> decode;
    std::once_flag once;
    Image8U image;
    bool done = false;
  };
  std::shared_ptr<State> state_;
};

}  // namespace dlvins
