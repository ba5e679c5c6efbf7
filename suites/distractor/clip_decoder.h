// Decoding distractor clips lives in a module, libeh_video.so, loaded the first time a clip is
// decoded: OpenCV's video I/O brings about 200 shared libraries (FFmpeg, GStreamer, GDAL, ...)
// whose loading costs about 0.2 s of CPU at every start of a process that never decodes one.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "common/module.h"
#include "common/status.h"

namespace eh::suites::distractor {

/// The module's file name.
inline constexpr const char* kVideoModuleFile = "libeh_video.so";

/// The environment variable that names the module's path (the last place looked in).
inline constexpr const char* kVideoModuleVariable = "EVALHARNESS_VIDEO_MODULE";

/// Bumped whenever VideoModuleV1 changes.
inline constexpr uint32_t kVideoModuleAbi = 1;

/// Frames of one clip: each 3 planes R, G, B of height×width bytes, rows top-down.
using ClipFrames = std::vector<std::vector<uint8_t>>;

/// What the module exports.
struct VideoModuleV1 {
  ModuleHeader header;  ///< kVideoModuleAbi and the module's build; must match this binary's
  /// Decodes up to `max_frames` frames of the clip at `path` (always with FFmpeg), each resized
  /// to width×height (area filter), RGB or grey replicated into 3 channels, channels-first.
  /// Empty if the clip does not open or yields no frame. Never throws.
  ClipFrames (*decode)(const std::string& path, int max_frames, int width, int height,
                       bool grayscale);
};

/// Loads the module (once per process; later calls return the same entry or the same error):
/// kUnavailable when it is missing, cannot be loaded, or comes from another build.
Result<const VideoModuleV1*> LoadVideoModule();

}  // namespace eh::suites::distractor

/// The module's entry point, looked up with dlsym; defined in the module only. It returns its
/// VideoModuleV1 table as `const void*`, the type the generic loader calls every entry through
/// (calling a function through another function type is undefined behaviour).
extern "C" const void* evalharness_video_v1();
