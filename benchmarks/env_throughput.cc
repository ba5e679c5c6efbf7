// Environment overhead: Environment::Step against bare MuJoCo loops doing the same physics
// (state-only) or the same physics plus one render per agent step (pixels), in one run.
// Prints items/s (physics steps or frames, wall-clock) and the env/bare ratios at the end.
//
//   bench_env --benchmark_repetitions=5      # ratios use the medians (repetitions interleaved)
#include <benchmark/benchmark.h>
#include <mujoco/mujoco.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "suites/distractor/compositing.h"
#include "suites/dmc/cartpole.h"
#include "suites/mujoco/model.h"
#include "suites/registry.h"
#include "suites/render/gl_settings.h"
#include "suites/render/osmesa_context.h"

namespace eh::bench {
namespace {

constexpr const char* kTask = "dmc/cartpole-swingup";
constexpr int kActionRepeat = 8;  // cartpole's pixel-benchmark default
constexpr int kAgentStepsPerEpisode = 1000 / kActionRepeat;
constexpr int kSize = 84;
constexpr double kPi = 3.14159265358979323846;
// Untimed agent steps before each measurement: llvmpipe JIT-compiles shader variants on a new
// context's first draws, a one-off cost that would otherwise land in whichever loop made the
// context.
constexpr int kWarmupSteps = 5;

// The same state-independent action script in every loop, so they integrate the same motion.
double ScriptedAction(int t) { return std::sin(0.3 * t) + 0.3; }

void FailBenchmark(benchmark::State& state, const Error& error) {
  state.SkipWithError(error.message.c_str());
}

// --- environment loops ------------------------------------------------------------------------

// Agent steps through Environment::Step; items are physics steps (or frames, for pixels).
void RunEnvironment(benchmark::State& state, const suites::EnvOptions& options, bool count_frames) {
  auto env = suites::MakeEnvironment(kTask, options);
  if (!env) return FailBenchmark(state, env.error());
  suites::TimeStep ts;
  suites::Action action;
  action.continuous = {0.0};
  uint64_t seed = 0;
  if (auto s = (*env)->Reset(seed++, &ts); !s) return FailBenchmark(state, s.error());
  int t = 0;
  for (; t < kWarmupSteps; ++t) {
    action.continuous[0] = ScriptedAction(t);
    if (auto s = (*env)->Step(action, &ts); !s) return FailBenchmark(state, s.error());
  }
  int64_t physics_steps = 0;
  int64_t frames = 0;
  for (auto _ : state) {
    if (ts.last()) {
      if (auto s = (*env)->Reset(seed++, &ts); !s) return FailBenchmark(state, s.error());
      t = 0;
    }
    action.continuous[0] = ScriptedAction(t++);
    if (auto s = (*env)->Step(action, &ts); !s) return FailBenchmark(state, s.error());
    physics_steps += ts.env_steps;  // cartpole: one physics substep per control step
    ++frames;
    benchmark::DoNotOptimize(ts.reward);
  }
  state.SetItemsProcessed(count_frames ? frames : physics_steps);
}

void BM_EnvStatePhysics(benchmark::State& state) {
  suites::EnvOptions options;
  options.pixels = false;
  options.state = true;
  options.action_repeat = kActionRepeat;
  RunEnvironment(state, options, /*count_frames=*/false);
}

void BM_EnvPixels(benchmark::State& state, const std::string& setting) {
  suites::EnvOptions options;
  options.pixels = true;
  options.state = true;
  options.frame_stack = 3;
  options.action_repeat = kActionRepeat;
  options.render = {setting, kSize, kSize};
  RunEnvironment(state, options, /*count_frames=*/true);
}

// The fast pipeline with the natural-video distractor: floor hidden, skybox off, depth read back
// and the current clip frame composited behind the robot. Clips are capped at 200 frames so the
// one-off decoding stays short; the per-frame cost does not depend on the cap.
void BM_EnvPixelsVideo(benchmark::State& state, const std::string& setting) {
  suites::EnvOptions options;
  options.pixels = true;
  options.state = true;
  options.frame_stack = 3;
  options.action_repeat = kActionRepeat;
  options.render = {setting, kSize, kSize};
  options.pipeline.distractor = categories::Distractor::kNaturalVideo;
  options.distractor.max_frames_per_clip = 200;
  RunEnvironment(state, options, /*count_frames=*/true);
}

// --- bare loops -------------------------------------------------------------------------------

// A cartpole model and data in the swing-up start state, owned.
struct BareSim {
  suites::mujoco::ModelPtr model;
  suites::mujoco::DataPtr data;

  static Result<BareSim> Make() {
    auto model = suites::mujoco::LoadModelFromString(suites::dmc::MakeCartpoleSwingup()->ModelXml(),
                                                     "cartpole.xml");
    if (!model) return tl::unexpected(model.error());
    auto data = suites::mujoco::MakeData(**model);
    if (!data) return tl::unexpected(data.error());
    BareSim sim{std::move(*model), std::move(*data)};
    sim.ResetEpisode();
    return sim;
  }

  void ResetEpisode() {
    mj_resetData(model.get(), data.get());
    data->qpos[1] = kPi;
    mj_forward(model.get(), data.get());
  }

  // One agent step of physics: the clipped action held for kActionRepeat mj_step calls, with
  // or without dm_control's trailing mj_step1 per control step.
  void AgentStep(int t, bool with_step1) {
    data->ctrl[0] = std::clamp(ScriptedAction(t), -1.0, 1.0);
    for (int i = 0; i < kActionRepeat; ++i) {
      mj_step(model.get(), data.get());
      if (with_step1) mj_step1(model.get(), data.get());
    }
  }
};

void RunBarePhysics(benchmark::State& state, bool with_step1) {
  auto sim = BareSim::Make();
  if (!sim) return FailBenchmark(state, sim.error());
  int t = 0;
  for (auto _ : state) {
    if (t == kAgentStepsPerEpisode) {
      sim->ResetEpisode();
      t = 0;
    }
    sim->AgentStep(t++, with_step1);
    benchmark::DoNotOptimize(sim->data->qpos[0]);
  }
  state.SetItemsProcessed(state.iterations() * kActionRepeat);
}

void BM_BareMjStep(benchmark::State& state) { RunBarePhysics(state, /*with_step1=*/false); }

void BM_BareMjStepPlusStep1(benchmark::State& state) { RunBarePhysics(state, /*with_step1=*/true); }

// MuJoCo's visualisation and GL state, freed in the right order (GL objects while the context
// is still alive).
struct BareGl {
  mjvScene scene;
  mjrContext context;
  mjvOption option;
  mjvCamera camera;
  BareGl() {
    mjv_defaultScene(&scene);
    mjr_defaultContext(&context);
    mjv_defaultOption(&option);
    mjv_defaultCamera(&camera);
  }
  ~BareGl() {
    mjr_freeContext(&context);
    mjv_freeScene(&scene);
  }
  BareGl(const BareGl&) = delete;
  BareGl& operator=(const BareGl&) = delete;
};

// The same physics as the environment's agent step, then mjv_updateScene + mjr_render +
// mjr_readPixels with the same GL settings and size; items are frames.
// With `video_scene` the scene is the distractor's (floor hidden, skybox off) but nothing is
// composited: env-with-video against it isolates the depth read-back and compositing cost.
void RunBarePixels(benchmark::State& state, const std::string& setting, bool video_scene) {
  auto sim = BareSim::Make();
  if (!sim) return FailBenchmark(state, sim.error());
  auto settings = suites::render::LookupGlSettings(setting);
  if (!settings) return FailBenchmark(state, settings.error());
  if (video_scene) {
    suites::distractor::HideFloorPlanes(sim->model.get());
    *settings = suites::distractor::DistractorGlSettings(*settings);
  }
  auto osmesa = suites::render::OsmesaContext::Create(kSize, kSize);
  if (!osmesa) return FailBenchmark(state, osmesa.error());
  suites::render::ApplyToModel(*settings, kSize, kSize, sim->model.get());
  {
    BareGl gl;  // destroyed before the OSMesa context
    mjv_makeScene(sim->model.get(), &gl.scene, 1000);
    mjr_makeContext(sim->model.get(), &gl.context, mjFONTSCALE_50);
    mjr_setBuffer(mjFB_OFFSCREEN, &gl.context);
    suites::render::ApplyToScene(*settings, &gl.scene);
    gl.camera.type = mjCAMERA_FIXED;
    gl.camera.fixedcamid = 0;
    std::vector<unsigned char> rgb(static_cast<size_t>(kSize) * kSize * 3);
    const mjrRect viewport = {0, 0, kSize, kSize};
    int t = 0;
    auto agent_step = [&] {
      if (t == kAgentStepsPerEpisode) {
        sim->ResetEpisode();
        t = 0;
      }
      sim->AgentStep(t++, /*with_step1=*/false);
      mjv_updateScene(sim->model.get(), sim->data.get(), &gl.option, nullptr, &gl.camera, mjCAT_ALL,
                      &gl.scene);
      mjr_render(viewport, &gl.scene, &gl.context);
      mjr_readPixels(rgb.data(), nullptr, viewport, &gl.context);
    };
    for (int i = 0; i < kWarmupSteps; ++i) agent_step();
    for (auto _ : state) {
      agent_step();
      benchmark::DoNotOptimize(rgb.data());
    }
    state.SetItemsProcessed(state.iterations());
    if (auto s = (*osmesa)->MakeCurrent(); !s) return FailBenchmark(state, s.error());
  }
}

void BM_BarePixels(benchmark::State& state, const std::string& setting) {
  RunBarePixels(state, setting, /*video_scene=*/false);
}

void BM_BarePixelsVideoScene(benchmark::State& state, const std::string& setting) {
  RunBarePixels(state, setting, /*video_scene=*/true);
}

BENCHMARK(BM_EnvStatePhysics)->UseRealTime();
BENCHMARK(BM_BareMjStep)->UseRealTime();
BENCHMARK(BM_BareMjStepPlusStep1)->UseRealTime();
BENCHMARK_CAPTURE(BM_EnvPixels, fast, std::string("fast"))->UseRealTime();
BENCHMARK_CAPTURE(BM_BarePixels, fast, std::string("fast"))->UseRealTime();
BENCHMARK_CAPTURE(BM_EnvPixelsVideo, fast, std::string("fast"))->UseRealTime();
BENCHMARK_CAPTURE(BM_BarePixelsVideoScene, fast, std::string("fast"))->UseRealTime();
BENCHMARK_CAPTURE(BM_EnvPixels, dmc, std::string("dmc"))->UseRealTime();
BENCHMARK_CAPTURE(BM_BarePixels, dmc, std::string("dmc"))->UseRealTime();

// --- ratio report -----------------------------------------------------------------------------

// Console output as usual, plus each benchmark's items/s: the median aggregate when repetitions
// ran, else the single run's value.
class RatioReporter : public benchmark::ConsoleReporter {
 public:
  void ReportRuns(const std::vector<Run>& runs) override {
    ConsoleReporter::ReportRuns(runs);
    for (const Run& run : runs) {
      if (run.error_occurred) continue;
      const auto it = run.counters.find("items_per_second");
      if (it == run.counters.end()) continue;
      const std::string name = run.run_name.function_name;
      if (run.run_type == Run::RT_Aggregate) {
        if (run.aggregate_name == "median") medians_[name] = it->second.value;
      } else {
        singles_[name].push_back(it->second.value);
      }
    }
  }

  // items/s of `name`, or a negative number when it did not run.
  double Rate(const std::string& name) const {
    if (const auto it = medians_.find(name); it != medians_.end()) return it->second;
    const auto it = singles_.find(name);
    if (it == singles_.end() || it->second.empty()) return -1.0;
    std::vector<double> v = it->second;
    std::sort(v.begin(), v.end());
    return v[v.size() / 2];
  }

  void PrintRatios() const {
    std::printf("\nenv/bare throughput ratios (items/s, wall clock, %s):\n",
                medians_.empty() ? "single runs" : "medians of repetitions");
    Row("physics steps/s, state-only", "BM_EnvStatePhysics", "BM_BareMjStep");
    Row("physics steps/s vs mj_step+mj_step1", "BM_EnvStatePhysics", "BM_BareMjStepPlusStep1");
    Row("frames/s, fast", "BM_EnvPixels/fast", "BM_BarePixels/fast");
    Row("frames/s, dmc", "BM_EnvPixels/dmc", "BM_BarePixels/dmc");
    Row("frames/s, fast+video vs bare", "BM_EnvPixelsVideo/fast", "BM_BarePixels/fast");
    Row("frames/s, fast+video vs fast env", "BM_EnvPixelsVideo/fast", "BM_EnvPixels/fast");
    Row("frames/s, fast+video vs bare video scene", "BM_EnvPixelsVideo/fast",
        "BM_BarePixelsVideoScene/fast");
    // Overheads as extra time per frame, the figure the 15 % target is stated in. The first is
    // the whole pipeline change (which also stops drawing floor and skybox); the second is the
    // depth read-back plus compositing alone, against a bare loop drawing the same scene.
    Overhead("natural-video pipeline vs fast env", "BM_EnvPixelsVideo/fast", "BM_EnvPixels/fast");
    Overhead("depth + compositing vs bare video scene", "BM_EnvPixelsVideo/fast",
             "BM_BarePixelsVideoScene/fast");
  }

 private:
  void Overhead(const char* label, const std::string& with, const std::string& without) const {
    const double w = Rate(with), wo = Rate(without);
    if (w <= 0.0 || wo <= 0.0) return;
    std::printf("  overhead, %-40s %+.1f %% time per frame\n", label, 100.0 * (wo / w - 1.0));
  }

  void Row(const char* label, const std::string& env, const std::string& bare) const {
    const double e = Rate(env), b = Rate(bare);
    if (e <= 0.0 || b <= 0.0) {
      std::printf("  %-42s (not run)\n", label);
      return;
    }
    std::printf("  %-42s env %12.1f  bare %12.1f  ratio %.3f\n", label, e, b, e / b);
  }

  std::map<std::string, double> medians_;
  std::map<std::string, std::vector<double>> singles_;
};

}  // namespace
}  // namespace eh::bench

int main(int argc, char** argv) {
  // Repetitions of different benchmarks run in random interleaved order by default, so a change
  // in machine load (other builds on a shared 2-core box) hits env and bare loops alike rather
  // than skewing one ratio. A later --benchmark_enable_random_interleaving=false overrides it.
  std::vector<char*> args(argv, argv + argc);
  std::string interleave = "--benchmark_enable_random_interleaving=true";
  args.insert(args.begin() + 1, interleave.data());
  int args_count = static_cast<int>(args.size());
  benchmark::Initialize(&args_count, args.data());
  argc = args_count;
  argv = args.data();
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  eh::bench::RatioReporter reporter;
  benchmark::RunSpecifiedBenchmarks(&reporter);
  reporter.PrintRatios();
  benchmark::Shutdown();
  return 0;
}
