#include "dlvins/core/image.h"

namespace dlvins {

LazyImage::LazyImage(std::filesystem::path path, Decoder decoder) : state_(std::make_shared<State>()) {
  state_->path = std::move(path);
  state_->decoder = std::move(decoder);
}

const Image8U& LazyImage::get() const {
  std::call_once(state_->once, [this] {
    state_->image = state_->decoder(state_->path);
    state_->done = true;
  });
  return state_->image;
}

bool LazyImage::decoded() const { return state_ && state_->done; }

}  // namespace dlvins
