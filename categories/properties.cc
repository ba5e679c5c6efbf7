#include "categories/properties.h"

namespace eh::categories {

std::string ToString(ActionType v) { return kActionTypeNames.ToString(v); }
std::string ToString(RewardDensity v) { return kRewardDensityNames.ToString(v); }
std::string ToString(Distractor v) { return kDistractorNames.ToString(v); }
std::string ToString(Centring v) { return kCentringNames.ToString(v); }
std::string ToString(Augmentation v) { return kAugmentationNames.ToString(v); }

Result<ActionType> ParseActionType(const std::string& s) { return kActionTypeNames.Parse(s); }
Result<RewardDensity> ParseRewardDensity(const std::string& s) {
  return kRewardDensityNames.Parse(s);
}
Result<Distractor> ParseDistractor(const std::string& s) { return kDistractorNames.Parse(s); }
Result<Centring> ParseCentring(const std::string& s) { return kCentringNames.Parse(s); }
Result<Augmentation> ParseAugmentation(const std::string& s) { return kAugmentationNames.Parse(s); }

}  // namespace eh::categories
