#include "suites/distractor/video_library.h"

#include <algorithm>
#include <cctype>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <numeric>
#include <system_error>

#include "suites/distractor/clip_decoder.h"

namespace eh::suites::distractor {
namespace {

namespace fs = std::filesystem;

// The folder's clips are part of the run's identity, so every message names the folder.
std::string FolderError(const std::string& dir, const std::string& what) {
  return "natural-video distractor: videos dir '" + dir + "' " + what;
}

bool HasVideoExtension(const fs::path& path) {
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  const auto known = VideoExtensions();
  return std::find(known.begin(), known.end(), ext) != known.end();
}

// SplitMix64's finaliser: turns the episode seed into an unrelated 64-bit value, so the video
// stream never replays the numbers the physics init draws from the same seed.
uint64_t MixSeed(uint64_t seed) {
  uint64_t z = seed + 0x9E3779B97F4A7C15ull;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

// The frames of clip `name` of `dir`, decoded by the video module (loaded on first use).
Result<ClipFrames> DecodeClip(const std::string& dir, const std::string& name, int max_frames,
                              int width, int height, bool grayscale) {
  auto module = LoadVideoModule();
  if (!module) {
    return Fail(ErrorCode::kUnavailable, "natural-video distractor needs " +
                                             std::string(kVideoModuleFile) + ": " +
                                             module.error().message);
  }
  return (*module)->decode((fs::path(dir) / name).string(), max_frames, width, height, grayscale);
}

}  // namespace

std::vector<std::string> VideoExtensions() { return {".avi", ".mp4", ".mkv", ".webm"}; }

Result<std::vector<std::string>> ListClipFiles(const std::string& dir) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) {
    return Fail(ErrorCode::kInvalidArgument, FolderError(dir, "does not exist or is not a folder"));
  }
  std::vector<std::string> names;
  for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    if (it->is_regular_file(ec) && HasVideoExtension(it->path())) {
      names.push_back(it->path().filename().string());
    }
  }
  if (ec) {
    return Fail(ErrorCode::kInvalidArgument, FolderError(dir, "cannot be read: " + ec.message()));
  }
  if (names.empty()) {
    return Fail(ErrorCode::kInvalidArgument,
                FolderError(dir, "holds no clip (*.avi, *.mp4, *.mkv, *.webm)"));
  }
  std::sort(names.begin(), names.end());
  return names;
}

Status CheckVideosUsable(const DistractorOptions& options) {
  auto names = ListClipFiles(options.videos_dir);
  EH_TRY(names);
  for (const auto& name : *names) {
    // One small frame is enough to know the clip decodes.
    auto frames = DecodeClip(options.videos_dir, name, 1, 8, 8, false);
    EH_TRY(frames);
    if (!frames->empty()) return {};
  }
  return Fail(ErrorCode::kInvalidArgument,
              FolderError(options.videos_dir, "holds no clip OpenCV can decode"));
}

std::string DescribeDistractor(const EnvOptions& options) {
  nlohmann::json j;
  j["type"] = categories::ToString(options.pipeline.distractor);
  if (options.pipeline.distractor == categories::Distractor::kNone) return j.dump();
  j["videos_dir"] = options.distractor.videos_dir;
  if (auto names = ListClipFiles(options.distractor.videos_dir)) {
    j["clips"] = *names;
  } else {
    j["error"] = names.error().message;
  }
  j["grayscale"] = options.distractor.grayscale;
  j["max_frames_per_clip"] = options.distractor.max_frames_per_clip;
  j["advance"] = "one frame per control step; clip order and start frame from the episode seed";
  j["mask"] = "depth at the far plane (sky and floor; floor planes hidden, skybox off)";
  return j.dump();
}

Result<std::unique_ptr<const VideoLibrary>> VideoLibrary::Load(const DistractorOptions& options,
                                                               int width, int height) {
  if (options.max_frames_per_clip < 1) {
    return Fail(ErrorCode::kInvalidArgument,
                "natural-video distractor: max_frames_per_clip must be at least 1");
  }
  auto names = ListClipFiles(options.videos_dir);
  EH_TRY(names);
  std::unique_ptr<VideoLibrary> library(new VideoLibrary(width, height));
  for (const auto& name : *names) {
    auto decoded = DecodeClip(options.videos_dir, name, options.max_frames_per_clip, width, height,
                              options.grayscale);
    EH_TRY(decoded);
    ClipFrames frames = std::move(*decoded);
    if (frames.empty()) {
      library->skipped_.push_back(name);
      continue;
    }
    library->names_.push_back(name);
    library->frames_.push_back(std::move(frames));
  }
  if (library->names_.empty()) {
    return Fail(ErrorCode::kInvalidArgument,
                FolderError(options.videos_dir, "holds no clip OpenCV can decode"));
  }
  return std::unique_ptr<const VideoLibrary>(std::move(library));
}

void VideoPlayer::Reset(uint64_t seed) {
  rng_.seed(MixSeed(seed));
  order_.resize(static_cast<size_t>(library_->num_clips()));
  std::iota(order_.begin(), order_.end(), 0);
  std::shuffle(order_.begin(), order_.end(), rng_);
  slot_ = 0;
  std::uniform_int_distribution<int> start(0, library_->num_frames(order_[0]) - 1);
  frame_ = start(rng_);
  start_frame_ = frame_;
  clips_shown_ = 1;
}

void VideoPlayer::Advance() {
  if (++frame_ < library_->num_frames(order_[slot_])) return;
  frame_ = 0;
  slot_ = (slot_ + 1) % static_cast<int>(order_.size());
  ++clips_shown_;
}

std::vector<std::string> VideoPlayer::EpisodeClips() const {
  std::vector<std::string> names;
  const int n = static_cast<int>(order_.size());
  for (int i = 0; i < clips_shown_; ++i) {
    names.push_back(library_->clips()[order_[i % n]]);
  }
  return names;
}

}  // namespace eh::suites::distractor
