#include "support/euroc_stereo.h"

#include "dlvins/core/so3.h"
#include "support/test_paths.h"

namespace dlvins::testing {

std::filesystem::path eurocClipMav0() { return sharedDir() / "data/euroc_MH_01_easy_clip/mav0"; }

EurocStereo loadEurocStereo() {
  EurocStereo s;
  s.cam0 = camera::loadCameraYaml(eurocClipMav0() / "cam0/sensor.yaml");
  s.cam1 = camera::loadCameraYaml(eurocClipMav0() / "cam1/sensor.yaml");
  s.T_C0_C1 = s.cam0.T_B_C.inverse() * s.cam1.T_B_C;
  s.E = so3::hat(s.T_C0_C1.translation()) * s.T_C0_C1.rotation();
  return s;
}

}  // namespace dlvins::testing
