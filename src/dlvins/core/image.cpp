#include "dlvins/core/image.h"

namespace dlvins {

LazyImage::LazyImage(std::filesystem::path path, Decoder decoder) : state_(std::make_shared<State>()) {
  state_->path = std::move(path);
  state_->decode = [decoder = std::move(decoder), file = state_->path] { return decoder(file); };
}

LazyImage::LazyImage(std::string label, std::function<Image8U()> decode) : state_(std::make_shared<State>()) {
  state_->path = std::move(label);
  state_->decode = std::move(decode);
}

LazyImage::LazyImage(Image8U image) : state_(std::make_shared<State>()) {
  state_->path = "<memory>";
  state_->image = std::move(image);
  state_->done = true;
  std::call_once(state_->once, [] {});
}

const Image8U& LazyImage::get() const {
  std::call_once(state_->once, [this] {
    state_->image = state_->decode();
    state_->done = true;
  });
  return state_->image;
}

bool LazyImage::decoded() const { return state_ && state_->done; }

}  // namespace dlvins
