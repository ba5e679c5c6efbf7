#include "categories/properties.h"

#include <array>
#include <utility>

#include "common/names.h"

namespace eh::categories {
namespace {

template <class E, size_t N>
using Table = std::array<std::pair<E, const char*>, N>;

constexpr Table<ActionType, 2> kActionTypes{
    {{ActionType::kDiscrete, "discrete"}, {ActionType::kContinuous, "continuous"}}};
constexpr Table<RewardDensity, 3> kDensities{{{RewardDensity::kDense, "dense"},
                                              {RewardDensity::kDensePlus, "dense+"},
                                              {RewardDensity::kSparse, "sparse"}}};
constexpr Table<Distractor, 2> kDistractors{
    {{Distractor::kNone, "none"}, {Distractor::kNaturalVideo, "natural-video"}}};
constexpr Table<Centring, 3> kCentrings{{{Centring::kCentred, "centred"},
                                         {Centring::kOffCentre, "off-centre"},
                                         {Centring::kZoomedOut, "zoomed-out"}}};
constexpr Table<Augmentation, 7> kAugmentations{
    {{Augmentation::kNone, "none"},
     {Augmentation::kCrop, "crop"},
     {Augmentation::kFlip, "flip"},
     {Augmentation::kRotate, "rotate"},
     {Augmentation::kShift, "shift"},
     {Augmentation::kIntensity, "intensity"},
     {Augmentation::kShiftIntensity, "shift+intensity"}}};

template <class E, size_t N>
std::string Name(const Table<E, N>& t, E v) {
  for (const auto& [e, s] : t) {
    if (e == v) return s;
  }
  return "?";
}

template <class E, size_t N>
Result<E> Parse(const Table<E, N>& t, const std::string& s, const char* kind) {
  std::vector<std::string> names;
  for (const auto& [e, n] : t) {
    if (s == n) return e;
    names.emplace_back(n);
  }
  return Fail(ErrorCode::kInvalidArgument, UnknownNameMessage(kind, s, names));
}

}  // namespace

std::string ToString(ActionType v) { return Name(kActionTypes, v); }
std::string ToString(RewardDensity v) { return Name(kDensities, v); }
std::string ToString(Distractor v) { return Name(kDistractors, v); }
std::string ToString(Centring v) { return Name(kCentrings, v); }
std::string ToString(Augmentation v) { return Name(kAugmentations, v); }

Result<ActionType> ParseActionType(const std::string& s) {
  return Parse(kActionTypes, s, "action type");
}
Result<RewardDensity> ParseRewardDensity(const std::string& s) {
  return Parse(kDensities, s, "reward density");
}
Result<Distractor> ParseDistractor(const std::string& s) {
  return Parse(kDistractors, s, "distractor");
}
Result<Centring> ParseCentring(const std::string& s) { return Parse(kCentrings, s, "centring"); }
Result<Augmentation> ParseAugmentation(const std::string& s) {
  return Parse(kAugmentations, s, "augmentation");
}

}  // namespace eh::categories
