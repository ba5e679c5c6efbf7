// Natural-video backgrounds: clips decoded once into memory, and a per-episode player over them.
//
// In distractor mode the environment composites the current video frame into every pixel where
// nothing was drawn (depth at the far plane). The floor planes are hidden and the skybox is off
// in that mode, so the background is sky and floor, as in DBC-style natural-video settings where
// the video fills everything behind the robot; rails and other decoration geoms stay.
#pragma once

#include <cstdint>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "common/status.h"
#include "suites/environment.h"

namespace eh::suites::distractor {

/// File name endings (lower case) that count as clips.
std::vector<std::string> VideoExtensions();

/// The clip file names (no folder) in `dir`, sorted; kInvalidArgument naming the folder if it is
/// missing, not a folder, or holds no file with a video extension.
Result<std::vector<std::string>> ListClipFiles(const std::string& dir);

/// OK if `options` name a folder with at least one clip OpenCV can open and read a frame from;
/// otherwise kInvalidArgument naming the folder. Cheap: decodes one frame per clip at most.
Status CheckVideosUsable(const DistractorOptions& options);

/// JSON text describing the distractor a run with `options` uses: {"type", "videos_dir",
/// "clips", "grayscale", "max_frames_per_clip", "advance", "mask"}; {"type":"none"} without one.
/// Lists the clip files found; an unreadable folder gives an "error" member instead of "clips".
std::string DescribeDistractor(const EnvOptions& options);

/// Every usable clip of a folder, decoded, resized to the render size (INTER_AREA), converted to
/// RGB (or grey replicated into 3 channels) and stored channels-first. Immutable once loaded.
class VideoLibrary {
 public:
  /// Decodes up to options.max_frames_per_clip frames of every clip in options.videos_dir.
  /// Clips that do not open or yield no frame are skipped; kInvalidArgument naming the folder if
  /// none is left (or the folder is missing or empty).
  static Result<std::unique_ptr<const VideoLibrary>> Load(const DistractorOptions& options,
                                                          int width, int height);

  /// Names of the decoded clips, sorted.
  const std::vector<std::string>& clips() const { return names_; }

  /// Names of clip files that were present but could not be decoded.
  const std::vector<std::string>& skipped() const { return skipped_; }

  /// Number of clips.
  int num_clips() const { return static_cast<int>(names_.size()); }

  /// Frames kept for clip `clip`.
  int num_frames(int clip) const { return static_cast<int>(frames_[clip].size()); }

  /// Frame `frame` of clip `clip`: 3 planes R, G, B of height×width bytes, rows top-down.
  const uint8_t* frame(int clip, int frame) const { return frames_[clip][frame].data(); }

  /// Frame width in pixels.
  int width() const { return width_; }

  /// Frame height in pixels.
  int height() const { return height_; }

 private:
  VideoLibrary(int width, int height) : width_(width), height_(height) {}

  int width_;
  int height_;
  std::vector<std::string> names_;
  std::vector<std::string> skipped_;
  std::vector<std::vector<std::vector<uint8_t>>> frames_;  ///< [clip][frame] CHW bytes
};

/// One environment's position in the video library: per episode a clip order and a start frame
/// drawn from the episode seed (its own RNG stream, independent of the physics init), then one
/// frame per control step, the next clip of the order following at a clip's end.
class VideoPlayer {
 public:
  /// Plays clips of `library`, which must outlive the player (the environment owns both).
  explicit VideoPlayer(const VideoLibrary* library) : library_(library) {}

  /// Starts an episode: shuffles the clip order and picks the start frame of its first clip from
  /// a mix of `seed`, so the physics initial state and the video draw do not share numbers.
  void Reset(uint64_t seed);

  /// Moves on one frame (one control step), to the next clip of the order at a clip's end.
  void Advance();

  /// The frame to show now (CHW, library width×height).
  const uint8_t* current() const { return library_->frame(order_[slot_], frame_); }

  /// Index into library clips() of the clip playing now.
  int current_clip() const { return order_[slot_]; }

  /// Frame index within the clip playing now.
  int current_frame() const { return frame_; }

  /// This episode's clip order (indices into library clips()).
  const std::vector<int>& order() const { return order_; }

  /// The frame this episode started at, in its first clip.
  int start_frame() const { return start_frame_; }

  /// Names of the clips this episode has shown so far, in the order shown (a clip appears again
  /// if the order wrapped round to it).
  std::vector<std::string> EpisodeClips() const;

 private:
  const VideoLibrary* library_;
  std::mt19937_64 rng_;
  std::vector<int> order_{0};
  int slot_ = 0;         ///< position in order_
  int frame_ = 0;        ///< frame in the current clip
  int start_frame_ = 0;  ///< first frame of the episode
  int clips_shown_ = 1;  ///< clips entered this episode, counting the first
};

}  // namespace eh::suites::distractor
