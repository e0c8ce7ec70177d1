#pragma once
/// \file
/// SIFT keypoints (OpenCV's cv::SIFT, Lowe's DoG detector) with RootSIFT descriptors, in the form
/// cvg/LightGlue's `sift_lightglue` weights read them (its OpenCV back-end):
///  - `px`: OpenCV's keypoint position moved by -0.25 px in x and y. OpenCV 4.6 always detects on
///    the image upsampled 2x by cv::resize (half-pixel centres: upsampled index j is source
///    coordinate j/2 - 0.25) but reports j/2; the shift gives (0,0) = centre of the top-left pixel,
///    the project's convention (checked by the 90-degree-rotation test).
///  - `scales`: cv::KeyPoint::size [px of the input image], the diameter of the keypoint's
///    neighbourhood, 2x the Gaussian scale sigma it was detected at (what LightGlue's OpenCV path
///    feeds its positional encoding, unnormalized).
///  - `orientations`: cv::KeyPoint::angle in radians, [0, 2 pi), measured from the +x axis towards
///    the +y axis of the image (y down: clockwise as displayed). Rotating the image content by
///    +theta in that sense adds theta (mod 2 pi).
///  - `descriptors`: 128 RootSIFT values per row (L1-normalize, square root, L2-normalize, as
///    LightGlue's `sift_to_rootsift`): non-negative, unit L2 norm.
///  - `scores`: DoG response / the largest response among the returned keypoints, in (0, 1],
///    best first (the response is |DoG| at the refined extremum, relative like gftt's scores).
/// Keypoints at the same pixel (OpenCV repeats a keypoint for each orientation peak) are reduced
/// to the strongest one (then the smallest |angle|), as LightGlue's filter_dog_point does with
/// nms_radius 0. Detector settings are LightGlue's OpenCV ones (contrast threshold 0.0066667,
/// COLMAP's; edge threshold 10; 4 layers per octave). Of ExtractorOptions only `descriptors` is
/// read: spacing comes from the tracker's mask, and LightGlue's SIFT has no minimum distance.
/// Cost: OpenCV builds the pyramid on the 2x image, ~0.2 s for 752x480 on one loaded core, so
/// this suits matching and benchmarks more than a 20 Hz LK front-end.

#include "dlvins/frontend/extractor.h"

namespace dlvins::frontend {

class SiftExtractor final : public Extractor {
 public:
  explicit SiftExtractor(const ExtractorOptions& options);
  std::string name() const override { return "sift"; }
  Keypoints extract(const Image8U& image, int max_keypoints, const Mask* mask) override;

  /// Half-pixel shift OpenCV 4.6's SIFT positions carry (see the file comment) [px].
  static constexpr double kOpenCvOffsetPx = 0.25;

 private:
  ExtractorOptions options_;
};

}  // namespace dlvins::frontend
