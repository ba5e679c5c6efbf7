// Natural-video distractor: clip decoding, per-episode clip order from the seed, one frame per
// control step, an exact depth mask (equal to the segmentation render's), untouched robot pixels.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <set>
#include <string>
#include <vector>

#include "suites/distractor/video_library.h"
#include "suites/dmc/cartpole.h"
#include "suites/dmc/dmc_task.h"
#include "suites/registry.h"
#include "tests/support/temp_folder.h"

namespace eh::suites::distractor {
namespace {

constexpr int kSize = 48;
// Small caps keep decoding (four opencv-doc clips) to a few tens of milliseconds per library.
constexpr int kFrames = 24;

DistractorOptions Videos(bool grayscale = false) {
  DistractorOptions o;
  o.grayscale = grayscale;
  o.max_frames_per_clip = kFrames;
  return o;
}

EnvOptions DistractorEnv(int action_repeat, bool video = true) {
  EnvOptions o;
  o.pixels = true;
  o.state = true;
  o.frame_stack = 2;
  o.action_repeat = action_repeat;
  o.render = {"fast", kSize, kSize};
  if (video) o.pipeline.distractor = categories::Distractor::kNaturalVideo;
  o.distractor = Videos();
  return o;
}

std::unique_ptr<dmc::DmcTask> Make(const EnvOptions& options) {
  auto env = dmc::DmcTask::Create(dmc::MakeCartpoleSwingup(), options);
  EXPECT_TRUE(env) << env.error().message;
  return env ? std::move(*env) : nullptr;
}

Action Act(double u) {
  Action a;
  a.continuous = {u};
  return a;
}

// The newest frame of a stacked observation (CHW, the last 3 planes).
const uint8_t* Newest(const TimeStep& ts, int frame_stack) {
  return ts.observation.pixels.data() + static_cast<size_t>(frame_stack - 1) * 3 * kSize * kSize;
}

TEST(VideoLibrary, DecodesTheOpencvDocClips) {
  auto library = VideoLibrary::Load(Videos(), kSize, 32);
  ASSERT_TRUE(library) << library.error().message;
  const auto& clips = (*library)->clips();
  for (const char* name : {"Megamind.avi", "tree.avi", "vtest.avi"}) {
    EXPECT_NE(std::find(clips.begin(), clips.end(), name), clips.end()) << name;
  }
  EXPECT_TRUE(std::is_sorted(clips.begin(), clips.end()));
  for (int c = 0; c < (*library)->num_clips(); ++c) {
    EXPECT_EQ((*library)->num_frames(c), kFrames) << clips[c];  // every clip is longer than that
    // Real footage: frames vary within and between themselves (the Megamind clips open with
    // black frames, so only the other two are checked).
    if (clips[c] != "vtest.avi" && clips[c] != "tree.avi") continue;
    const uint8_t* a = (*library)->frame(c, 0);
    const uint8_t* b = (*library)->frame(c, kFrames - 1);
    std::set<uint8_t> values(a, a + 3 * kSize * 32);
    EXPECT_GT(values.size(), 20u) << clips[c];
    EXPECT_NE(std::vector<uint8_t>(a, a + 3 * kSize * 32),
              std::vector<uint8_t>(b, b + 3 * kSize * 32))
        << clips[c];
  }
}

TEST(VideoLibrary, GrayscaleReplicatesOneChannel) {
  auto library = VideoLibrary::Load(Videos(/*grayscale=*/true), kSize, kSize);
  ASSERT_TRUE(library) << library.error().message;
  const size_t plane = kSize * kSize;
  const uint8_t* f = (*library)->frame(0, 3);
  for (size_t i = 0; i < plane; ++i) {
    ASSERT_EQ(f[i], f[plane + i]);
    ASSERT_EQ(f[i], f[2 * plane + i]);
  }
}

TEST(VideoLibrary, MissingEmptyAndUndecodableFoldersAreInvalid) {
  auto missing = VideoLibrary::Load(DistractorOptions{"/nonexistent/videos", false, 10}, 32, 32);
  ASSERT_FALSE(missing);
  EXPECT_EQ(missing.error().code, ErrorCode::kInvalidArgument);
  EXPECT_NE(missing.error().message.find("'/nonexistent/videos' does not exist"), std::string::npos)
      << missing.error().message;

  const eh::testing::TempFolder dir("eh_videos_");
  std::ofstream(dir.path() / "notes.txt") << "not a clip";
  auto empty = VideoLibrary::Load(DistractorOptions{dir.path().string(), false, 10}, 32, 32);
  ASSERT_FALSE(empty);
  EXPECT_EQ(empty.error().code, ErrorCode::kInvalidArgument);
  EXPECT_NE(empty.error().message.find("holds no clip"), std::string::npos)
      << empty.error().message;
  EXPECT_NE(empty.error().message.find(dir.path().string()), std::string::npos);

  std::ofstream(dir.path() / "broken.avi") << "this is not a video";
  const DistractorOptions broken{dir.path().string(), false, 10};
  auto undecodable = VideoLibrary::Load(broken, 32, 32);
  ASSERT_FALSE(undecodable);
  EXPECT_NE(undecodable.error().message.find("no clip OpenCV can decode"), std::string::npos)
      << undecodable.error().message;

  // CheckRunnable reports the same, so a run fails before it starts.
  EnvOptions options;
  options.pipeline.distractor = categories::Distractor::kNaturalVideo;
  options.distractor = broken;
  auto status = CheckRunnable("dmc/cartpole-swingup", options);
  ASSERT_FALSE(status);
  EXPECT_EQ(status.error().code, ErrorCode::kInvalidArgument);
  EXPECT_NE(status.error().message.find("no clip OpenCV can decode"), std::string::npos);
  // And so does building the environment.
  auto env = MakeEnvironment("dmc/cartpole-swingup", options);
  ASSERT_FALSE(env);
  EXPECT_EQ(env.error().code, ErrorCode::kInvalidArgument);
}

TEST(VideoLibrary, DescriptionNamesFolderClipsAndMode) {
  EnvOptions options;
  EXPECT_EQ(DescribeDistractor(options), R"({"type":"none"})");
  options.pipeline.distractor = categories::Distractor::kNaturalVideo;
  options.distractor.grayscale = true;
  const std::string text = DescribeDistractor(options);
  for (const char* part :
       {R"("type":"natural-video")", R"("videos_dir":"/usr/share/doc/opencv-doc/examples/data")",
        R"("vtest.avi")", R"("grayscale":true)"}) {
    EXPECT_NE(text.find(part), std::string::npos) << part << " in " << text;
  }
}

TEST(VideoPlayer, SeedFixesOrderAndStartAndClipsFollowEachOther) {
  auto library = VideoLibrary::Load(Videos(), 16, 16);
  ASSERT_TRUE(library) << library.error().message;
  VideoPlayer a(library->get()), b(library->get());
  a.Reset(7);
  b.Reset(7);
  EXPECT_EQ(a.order(), b.order());
  EXPECT_EQ(a.start_frame(), b.start_frame());
  std::set<std::pair<std::vector<int>, int>> draws;
  for (uint64_t seed = 0; seed < 8; ++seed) {
    a.Reset(seed);
    draws.insert({a.order(), a.start_frame()});
  }
  EXPECT_GT(draws.size(), 4u);

  // Play to the end of the first clip: the second clip of the order starts at frame 0.
  a.Reset(3);
  const int first = a.current_clip();
  for (int f = a.start_frame(); f < kFrames - 1; ++f) a.Advance();
  EXPECT_EQ(a.current_clip(), first);
  EXPECT_EQ(a.EpisodeClips().size(), 1u);
  a.Advance();
  EXPECT_EQ(a.current_clip(), a.order()[1]);
  EXPECT_EQ(a.current_frame(), 0);
  const auto shown = a.EpisodeClips();
  ASSERT_EQ(shown.size(), 2u);
  EXPECT_EQ(shown[0], (*library)->clips()[first]);
  EXPECT_EQ(shown[1], (*library)->clips()[a.order()[1]]);
}

TEST(DistractorEnv, SameSeedSamePixelsOtherSeedsOtherVideo) {
  auto a = Make(DistractorEnv(8));
  auto b = Make(DistractorEnv(8));
  TimeStep ta, tb;
  ASSERT_TRUE(a->Reset(11, &ta));
  ASSERT_TRUE(b->Reset(11, &tb));
  EXPECT_EQ(ta.observation.pixels, tb.observation.pixels);
  for (int t = 0; t < 3; ++t) {
    ASSERT_TRUE(a->Step(Act(0.5), &ta));
    ASSERT_TRUE(b->Step(Act(0.5), &tb));
    ASSERT_EQ(ta.observation.pixels, tb.observation.pixels) << t;
  }
  ASSERT_TRUE(a->Reset(11, &ta));
  int differing = 0;
  for (uint64_t seed = 12; seed < 16; ++seed) {
    ASSERT_TRUE(b->Reset(seed, &tb));
    differing += tb.observation.pixels != ta.observation.pixels ? 1 : 0;
  }
  EXPECT_EQ(differing, 4);
}

// Background pixels of each observation are exactly the frame the player is at, and the player
// moves one frame per control step: every action_repeat-th frame between agent steps.
void CheckFramesAdvancePerControlStep(int action_repeat) {
  auto env = Make(DistractorEnv(action_repeat));
  TimeStep ts;
  ASSERT_TRUE(env->Reset(5, &ts));
  const VideoPlayer* player_ptr = env->video_player();
  const VideoLibrary* library_ptr = env->video_library();
  ASSERT_TRUE(player_ptr != nullptr && library_ptr != nullptr);
  const VideoPlayer& player = *player_ptr;
  const VideoLibrary& library = *library_ptr;
  const int start = player.start_frame();
  const size_t plane = kSize * kSize;
  std::vector<uint8_t> previous;
  for (int step = 0; step <= 4; ++step) {
    if (step > 0) {
      ASSERT_TRUE(env->Step(Act(0.3), &ts));
      EXPECT_EQ(ts.env_steps, action_repeat);
    }
    // Position within the clip order after step·repeat control steps, clips following each
    // other (several times over with the short test clips).
    int slot = 0, frame = start;
    for (int left = step * action_repeat; left > 0;) {
      const int remaining = library.num_frames(player.order()[slot]) - frame;
      if (left < remaining) {
        frame += left;
        break;
      }
      left -= remaining;
      frame = 0;
      slot = (slot + 1) % library.num_clips();
    }
    const int clip = player.order()[slot];
    ASSERT_EQ(player.current_clip(), clip) << step;
    ASSERT_EQ(player.current_frame(), frame) << step;
    const uint8_t* video = library.frame(clip, frame);
    const uint8_t* pixels = Newest(ts, 2);
    const auto& mask = env->background_mask();
    int background = 0;
    for (size_t i = 0; i < plane; ++i) {
      if (!mask[i]) continue;
      ++background;
      for (size_t c = 0; c < 3; ++c) ASSERT_EQ(pixels[c * plane + i], video[c * plane + i]) << i;
    }
    EXPECT_GT(background, static_cast<int>(plane / 2));  // sky and floor: most of the frame
    std::vector<uint8_t> now(pixels, pixels + 3 * plane);
    if (step > 0) {
      EXPECT_NE(now, previous) << "background did not change at step " << step;
    }
    previous = now;
  }
}

TEST(DistractorEnv, FramesAdvanceOnePerControlStep) {
  CheckFramesAdvancePerControlStep(8);
  CheckFramesAdvancePerControlStep(2);
}

// One pair of environments (video and plain) checks both that the depth mask equals the
// segmentation render's background pixel for pixel, and that every pixel the mask keeps is the
// normal render's pixel, over several states.
TEST(DistractorEnv, DepthMaskIsExactAndRobotPixelsAreThoseOfTheNormalRender) {
  auto video = Make(DistractorEnv(8));
  auto plain = Make(DistractorEnv(8, /*video=*/false));
  TimeStep tv, tp;
  ASSERT_TRUE(video->Reset(9, &tv));
  ASSERT_TRUE(plain->Reset(9, &tp));
  // The physics initial state is the same as without the distractor: the video has its own RNG
  // stream.
  EXPECT_EQ(tv.observation.state, tp.observation.state);
  const size_t plane = kSize * kSize;
  for (int step = 0; step < 8; ++step) {
    if (step > 0) {
      const double u = step % 2 ? 1.0 : -0.7;
      ASSERT_TRUE(video->Step(Act(u), &tv));
      ASSERT_TRUE(plain->Step(Act(u), &tp));
    }
    const uint8_t* a = Newest(tv, 2);
    const uint8_t* b = Newest(tp, 2);
    const auto& mask = video->background_mask();
    int kept = 0;
    for (size_t i = 0; i < plane; ++i) {
      if (mask[i]) continue;
      ++kept;
      for (size_t c = 0; c < 3; ++c) ASSERT_EQ(a[c * plane + i], b[c * plane + i]) << i;
    }
    EXPECT_GT(kept, 20);  // cart, pole and rails are in view

    std::vector<int> ids;
    ASSERT_TRUE(video->RenderSegmentationMask(&ids));
    int mismatches = 0;
    for (size_t i = 0; i < ids.size(); ++i) {
      mismatches += (mask[i] == 1) != (ids[i] == -1) ? 1 : 0;
    }
    EXPECT_EQ(mismatches, 0) << "step " << step;
  }
}

}  // namespace
}  // namespace eh::suites::distractor
