#include "suites/distractor/clip_decoder.h"

#include <fmt/format.h>

#include "common/module.h"

namespace eh::suites::distractor {
namespace {

Result<const VideoModuleV1*> Load() {
  auto table = LoadModule({kVideoModuleFile, kVideoModuleVariable, "evalharness_video_v1"});
  if (!table) return tl::unexpected(table.error());
  const auto* entry = static_cast<const VideoModuleV1*>(*table);
  if (entry->abi != kVideoModuleAbi || !entry->build || std::string(entry->build) != BuildId()) {
    return Fail(ErrorCode::kUnavailable,
                fmt::format("{} is from another build ({}; this binary is {}): rebuild or "
                            "install both together",
                            kVideoModuleFile, entry->build ? entry->build : "?", BuildId()));
  }
  return entry;
}

}  // namespace

Result<const VideoModuleV1*> LoadVideoModule() {
  static const Result<const VideoModuleV1*> loaded = Load();  // once per process
  return loaded;
}

}  // namespace eh::suites::distractor
