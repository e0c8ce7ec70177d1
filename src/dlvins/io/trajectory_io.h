#pragma once
/// \file
/// Trajectory files: TUM (`t x y z qx qy qz qw`, seconds), position-only TUM (`t x y z`),
/// ASL/EuRoC CSV (ns, p, q_wxyz [, v, b_w, b_a]; 8 or 17 columns) and KITTI (12 values of a
/// row-major 3x4 pose per line, no time).

#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "dlvins/io/trajectory.h"

namespace dlvins::io {

enum class TrajectoryFormat { Auto, Tum, TumXyz, Asl, Kitti };

/// "auto", "tum", "txyz", "asl" (alias "euroc"), "kitti"; InputError (field "--format") otherwise.
TrajectoryFormat parseTrajectoryFormat(std::string_view name);
std::string_view formatName(TrajectoryFormat format);
std::vector<std::string> trajectoryFormatNames();

/// Detects the format from the first data line: commas -> ASL, 8 fields -> TUM, 12 -> KITTI,
/// 4 -> TUM position-only. InputError naming the file and line when nothing fits.
TrajectoryFormat detectTrajectoryFormat(const std::filesystem::path& path);

struct TrajectoryReadOptions {
  TrajectoryFormat format = TrajectoryFormat::Auto;
  /// Keep poses that repeat the previous stamp (evo does; some estimators write them). Off by
  /// default: a repeated stamp is usually a bug in the writer and is reported as an error.
  bool allow_duplicate_stamps = false;
  /// Appended to the error about a repeated stamp: how the caller accepts them ("" = nothing).
  std::string duplicate_hint{};
};

/// Reads a trajectory. Every value must be finite, quaternions non-zero (they are normalized),
/// stamps strictly increasing, and the file must hold at least one pose; otherwise InputError
/// naming the file, line and field.
Trajectory readTrajectory(const std::filesystem::path& path, const TrajectoryReadOptions& options);
Trajectory readTrajectory(const std::filesystem::path& path, TrajectoryFormat format = TrajectoryFormat::Auto);

/// One pose as a TUM line ("t tx ty tz qx qy qz qw\n"), as writeTrajectory writes it.
std::string tumLine(Timestamp t, const SE3& T);
/// Writes in the given format (Auto means TUM). The file is written to a temporary name and
/// renamed, so an existing file is never left half-written.
void writeTrajectory(const Trajectory& trajectory, const std::filesystem::path& path,
                     TrajectoryFormat format = TrajectoryFormat::Tum);

}  // namespace dlvins::io
