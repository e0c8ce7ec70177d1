#pragma once
/// \file
/// A plain 8-bit image buffer (no OpenCV type crosses module boundaries) and a lazily decoded image.

#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <mutex>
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

/// An image file that is decoded on first access, once, and shared by copies of the handle.
class LazyImage {
 public:
  using Decoder = std::function<Image8U(const std::filesystem::path&)>;

  LazyImage() = default;
  LazyImage(std::filesystem::path path, Decoder decoder);

  const std::filesystem::path& path() const { return state_->path; }
  /// Decodes on the first call (thread-safe); throws what the decoder throws.
  const Image8U& get() const;
  bool decoded() const;
  bool valid() const { return state_ != nullptr; }

 private:
  struct State {
    std::filesystem::path path;
    Decoder decoder;
    std::once_flag once;
    Image8U image;
    bool done = false;
  };
  std::shared_ptr<State> state_;
};

}  // namespace dlvins
