#include "suites/distractor/video_library.h"

#include <algorithm>
#include <cctype>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <numeric>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>
#include <system_error>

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

// Converts one decoded BGR (or grey) frame into the library's CHW RGB layout at width×height.
void ToChw(const cv::Mat& decoded, int width, int height, bool grayscale, cv::Mat* resized,
           cv::Mat* converted, std::vector<uint8_t>* out) {
  // INTER_AREA averages source pixels, the right filter for the large down-scales here.
  cv::resize(decoded, *resized, cv::Size(width, height), 0.0, 0.0, cv::INTER_AREA);
  const size_t plane = static_cast<size_t>(width) * height;
  out->resize(3 * plane);
  uint8_t* r = out->data();
  uint8_t* g = r + plane;
  uint8_t* b = g + plane;
  if (grayscale) {
    if (resized->channels() == 1) {
      *converted = *resized;
    } else {
      cv::cvtColor(*resized, *converted, cv::COLOR_BGR2GRAY);
    }
    for (int y = 0; y < height; ++y) {
      const uint8_t* src = converted->ptr<uint8_t>(y);
      const size_t row = static_cast<size_t>(y) * width;
      std::copy(src, src + width, r + row);
      std::copy(src, src + width, g + row);
      std::copy(src, src + width, b + row);
    }
    return;
  }
  if (resized->channels() == 1) {
    cv::cvtColor(*resized, *converted, cv::COLOR_GRAY2BGR);
  } else {
    *converted = *resized;
  }
  // OpenCV decodes BGR: the split into planes also swaps to RGB.
  for (int y = 0; y < height; ++y) {
    const uint8_t* src = converted->ptr<uint8_t>(y);
    const size_t row = static_cast<size_t>(y) * width;
    for (int x = 0; x < width; ++x) {
      b[row + x] = src[3 * x];
      g[row + x] = src[3 * x + 1];
      r[row + x] = src[3 * x + 2];
    }
  }
}

// Always FFmpeg: one decoder for every clip makes the decoded pixels (and so the observations) the
// same from run to run, independent of which GStreamer plugins happen to be installed.
cv::VideoCapture OpenClip(const std::string& dir, const std::string& name) {
  return cv::VideoCapture((fs::path(dir) / name).string(), cv::CAP_FFMPEG);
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
  if (!names) return tl::unexpected(names.error());
  cv::Mat frame;
  for (const auto& name : *names) {
    cv::VideoCapture capture = OpenClip(options.videos_dir, name);
    if (capture.isOpened() && capture.read(frame) && !frame.empty()) return {};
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
  if (!names) return tl::unexpected(names.error());
  std::unique_ptr<VideoLibrary> library(new VideoLibrary(width, height));
  cv::Mat decoded, resized, converted;
  for (const auto& name : *names) {
    cv::VideoCapture capture = OpenClip(options.videos_dir, name);
    std::vector<std::vector<uint8_t>> frames;
    while (capture.isOpened() && static_cast<int>(frames.size()) < options.max_frames_per_clip &&
           capture.read(decoded) && !decoded.empty()) {
      frames.emplace_back();
      ToChw(decoded, width, height, options.grayscale, &resized, &converted, &frames.back());
    }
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
