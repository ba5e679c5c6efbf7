// Contact sheets: what the agent sees over an episode, tiled into one image for a person.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "common/status.h"
#include "suites/environment.h"
#include "suites/external/task_registrations.h"

namespace eh::harness {

/// One RGB frame, row-major (height × width × 3).
struct RgbFrame {
  int width = 0;
  int height = 0;
  std::vector<uint8_t> rgb;
};

/// The newest frame of a stacked channels-first observation (the last 3 channels).
RgbFrame NewestFrame(const suites::Observation& obs, const suites::ObservationSpec& spec);

/// Tiles frames left to right, top to bottom, `columns` per row, with a 2-pixel gap.
RgbFrame Tile(const std::vector<RgbFrame>& frames, int columns);

/// Writes an RGB image as PNG (OpenCV imgcodecs); the file is replaced atomically.
Status WritePng(const RgbFrame& image, const std::string& path);

/// What `render` shows: one episode of a task under the given options.
struct ContactSheetRequest {
  std::string task;
  suites::EnvOptions env;
  uint64_t seed = 0;
  int steps = 0;    ///< agent steps to play (0 = the whole episode)
  int frames = 16;  ///< frames on the sheet, evenly spaced over the steps
  int columns = 8;
};

/// Plays one episode with uniform-random actions and returns the tiled frames. `tasks` builds
/// the environment (a registered task's command is started for it).
Result<RgbFrame> RenderContactSheet(
    const ContactSheetRequest& request,
    const suites::TaskCatalogue& tasks = suites::TaskCatalogue::Builtin());

}  // namespace eh::harness
