#pragma once
/// \file
/// The option descriptions (config/option_registry.h) of the estimator and of the structs it holds:
/// keys `estimator.*`, `estimator.imu.*`, `estimator.features.*`, `estimator.sfm.*`,
/// `estimator.alignment.*`, `estimator.covariance_*`; and of ImuNoise (the run's `imu.*` overrides).

#include "dlvins/core/imu_params.h"
#include "dlvins/estimator/estimator.h"

namespace dlvins::config {
class OptionScope;
}

namespace dlvins {
void describeOptions(config::OptionScope& scope, ImuNoise& options);
}
namespace dlvins::imu {
void describeOptions(config::OptionScope& scope, PreintegrationOptions& options);
}
namespace dlvins::init {
void describeOptions(config::OptionScope& scope, SfmOptions& options);
void describeOptions(config::OptionScope& scope, AlignmentOptions& options);
}  // namespace dlvins::init
namespace dlvins::estimator {
void describeOptions(config::OptionScope& scope, FeatureManagerOptions& options);
void describeOptions(config::OptionScope& scope, CovarianceWeightingOptions& options);
void describeOptions(config::OptionScope& scope, EstimatorOptions& options);
}  // namespace dlvins::estimator
