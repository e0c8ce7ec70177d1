#pragma once
/// \file
/// The `rosbag1` and `rosbag2` sources: camera and IMU topics of a bag (io/bag/bag_reader.h) as a
/// SensorSource. Topics, stamps (header or receive time), a time offset and the calibration come
/// from the source options (`reader.*`, usually set by a dataset config such as
/// configs/datasets/ntu_viral.yaml). Images of a stereo pair are paired by stamp within
/// `reader.sync_tolerance_ns`; unpaired images, stamps that go backwards on a topic and IMU gaps
/// are counted and logged, never passed on silently (BagSource::stats()). Pixels are decoded only
/// when a consumer asks for them; measurements leave in stamp order (a short reorder window absorbs
/// header stamps that arrive out of order across topics).

#include <filesystem>
#include <memory>

#include "dlvins/io/bag/bag_reader.h"
#include "dlvins/io/source.h"

namespace dlvins::io::bag {

struct BagSourceStats {
  std::uint64_t images = 0;            ///< image messages read on the camera topics
  std::uint64_t imu = 0;               ///< IMU messages read
  std::uint64_t frames = 0;            ///< frames emitted
  std::uint64_t unpaired = 0;          ///< images left without a partner within the tolerance (skipped)
  std::uint64_t backwards = 0;         ///< messages whose stamp did not increase on their topic (skipped)
  std::uint64_t imu_gaps = 0;          ///< IMU intervals longer than 2.5 periods of the nominal rate (kept, counted)
  Timestamp longest_imu_gap_ns = 0;
};

/// A sensor source over an open bag. `options.calibration` must name the calibration folder
/// (InputError naming `reader.calibration` otherwise); topics are checked up front (InputError
/// naming the bag and `reader.topics.*`, listing the topics that exist).
std::unique_ptr<SensorSource> makeBagSource(std::unique_ptr<BagReader> bag, const SourceOptions& options);

/// Registers the `rosbag1` and `rosbag2` sources (idempotent; the run does it).
void registerBagSources();

/// The bag source's counters (for a source made by makeBagSource; nullptr for any other).
const BagSourceStats* bagSourceStats(const SensorSource& source);

}  // namespace dlvins::io::bag
