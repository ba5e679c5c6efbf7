#include "suites/distractor/clip_decoder.h"

#include "common/module.h"

namespace eh::suites::distractor {
namespace {

Result<const VideoModuleV1*> Load() {
  auto header =
      LoadModule({kVideoModuleFile, kVideoModuleVariable, "evalharness_video_v1"}, kVideoModuleAbi);
  EH_TRY(header);
  // The header is the table's first member (common/module.h).
  return reinterpret_cast<const VideoModuleV1*>(*header);
}

}  // namespace

Result<const VideoModuleV1*> LoadVideoModule() {
  static const Result<const VideoModuleV1*> loaded = Load();  // once per process
  return loaded;
}

}  // namespace eh::suites::distractor
