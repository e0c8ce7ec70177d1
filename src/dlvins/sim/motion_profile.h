#pragma once
/// \file
/// Where the simulated motion comes from: a real trajectory file (any format trajectory IO reads)
/// or a built-in preset, turned into a smooth B-spline.

#include <string>
#include <vector>

#include "dlvins/sim/bspline_se3.h"

namespace dlvins::sim {

struct MotionOptions {
  std::string profile;          ///< trajectory file; empty = use `preset`
  std::string preset = "handheld";
  double duration_s = 60.0;     ///< length of the simulated sequence [s]; 0 = the whole profile
  double start_s = 0.0;         ///< skip this much of the profile [s]
  double knot_spacing_s = 0.1;  ///< B-spline knot spacing [s]; smaller keeps faster motion
  double max_gap_s = 2.0;       ///< a profile with a larger gap between stamps is rejected [s]
};

/// Names of the presets, for --help and errors:
///  - handheld:     EuRoC-like: static, hand-held IMU wake-up shake, then a flight through the room
///  - aerial_fast:  fast aerial motion (2-4 m/s) with banked turns
///  - ground_robot: slow (0.5 m/s) near-straight planar motion at a fixed height
///  - loop:         2 s at rest, then circles (radius 3 m) that revisit the same places every 20 s
///                  once at speed (for loop closure)
std::vector<std::string> motionPresetNames();

/// The simulated motion: the spline and the span of the sequence inside it.
struct Motion {
  BSplineSE3 spline;
  Timestamp begin_ns = 0;  ///< first stamp of the sequence (profile time, or a 2017 epoch for presets)
  Timestamp end_ns = 0;
  double durationS() const { return toSeconds(end_ns - begin_ns); }
};

/// Builds the spline. The profile's poses are taken as T_W_B of the body (IMU) frame, world z up.
/// Presets use EuRoC's body axes (x up, z forward), so EuRoC's cameras look ahead.
/// InputError: unreadable or malformed profile (from trajectory IO), a profile shorter than
/// start + duration or with a gap above max_gap_s (naming the line), an unknown preset.
/// The sequence spans [begin, begin + duration] (clipped to the spline).
Motion buildMotion(const MotionOptions& options);

}  // namespace dlvins::sim
