#include "services/model/humanoid_template.h"

namespace mocap::model {

int HumanoidTemplateIndex(std::string_view name) {
  for (size_t i = 0; i < kHumanoidTemplate.size(); ++i)
    if (kHumanoidTemplate[i].name == name) return static_cast<int>(i);
  return -1;
}

}  // namespace mocap::model
