#include "dlvins/estimator/estimator_failure.h"

namespace dlvins::estimator {

const char* name(FailureKind kind) {
  switch (kind) {
    case FailureKind::None:
      return "none";
    case FailureKind::NoImu:
      return "no_imu";
    case FailureKind::NonFiniteState:
      return "non_finite_state";
    case FailureKind::DivergedState:
      return "diverged_state";
    case FailureKind::BiasOutOfRange:
      return "bias_out_of_range";
    case FailureKind::TooFewLandmarks:
      return "too_few_landmarks";
    case FailureKind::VelocityJump:
      return "velocity_jump";
    case FailureKind::PositionJump:
      return "position_jump";
    case FailureKind::AttitudeJump:
      return "attitude_jump";
    case FailureKind::FrontendFailure:
      return "frontend_failure";
    case FailureKind::DataFault:
      return "data_fault";
  }
  return "unknown";
}

}  // namespace dlvins::estimator
