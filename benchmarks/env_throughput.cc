// Environment overhead: Environment::Step against bare MuJoCo loops doing the same physics
// (state-only, cartpole) or the same physics plus one render per agent step (pixels, every
// control-suite task and render setting), in one run. Prints items/s (physics steps or frames,
// wall-clock) and the env/bare ratios at the end.
//
//   bench_env --benchmark_repetitions=3      # ratios use the medians (repetitions interleaved)
//   bench_env --benchmark_filter=walker      # one task's benchmarks only
#include <benchmark/benchmark.h>
#include <mujoco/mujoco.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <map>
#include <memory>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "suites/distractor/compositing.h"
#include "suites/dmc/ball_in_cup.h"
#include "suites/dmc/cartpole.h"
#include "suites/dmc/cheetah.h"
#include "suites/dmc/finger.h"
#include "suites/dmc/hopper.h"
#include "suites/dmc/reacher.h"
#include "suites/dmc/walker.h"
#include "suites/mujoco/model.h"
#include "suites/registry.h"
#include "suites/render/gl_settings.h"
#include "suites/render/osmesa_context.h"

namespace eh::bench {
namespace {

constexpr int kSize = 84;
// Untimed agent steps before each measurement: llvmpipe JIT-compiles shader variants on a new
// context's first draws, a one-off cost that would otherwise land in whichever loop made the
// context.
constexpr int kWarmupSteps = 5;
// Seconds per repetition of each benchmark: 59 benchmarks × 3 repetitions must fit a few
// minutes on a shared 2-core box, and a few hundred frames per run keep the medians steady.
constexpr double kMinTime = 0.3;

// The control-suite tasks, as the registry lists them.
const std::vector<suites::ControlTask>& Tasks() { return suites::ControlTasks(); }

// The render settings every task is measured with, with and without the natural-video
// distractor ("dmc" over video is what the paper preset's C4-C7 cells render).
const std::vector<std::string>& Settings() {
  static const std::vector<std::string> settings = {"fast", "dmc"};
  return settings;
}

// The same state-independent action script in every loop, so they integrate the same motion;
// actuator i is phase-shifted so multi-actuator robots do not move all joints in lockstep.
double ScriptedAction(int t, int actuator) { return std::sin(0.3 * t + 1.1 * actuator) + 0.3; }

void FailBenchmark(benchmark::State& state, const Error& error) {
  state.SkipWithError(error.message.c_str());
}

// --- environment loops ------------------------------------------------------------------------

// Agent steps through Environment::Step at the task's default action repeat; items are frames
// (pixels) or physics steps (control steps × `substeps`).
void RunEnvironment(benchmark::State& state, const std::string& task,
                    const suites::EnvOptions& options, bool count_frames, int substeps) {
  auto env = suites::MakeEnvironment(task, options);
  if (!env) return FailBenchmark(state, env.error());
  suites::TimeStep ts;
  suites::Action action;
  const int nu = (*env)->spec().action.dim;
  action.continuous.assign(static_cast<size_t>(nu), 0.0);
  auto set_action = [&](int t) {
    for (int i = 0; i < nu; ++i) action.continuous[static_cast<size_t>(i)] = ScriptedAction(t, i);
  };
  uint64_t seed = 0;
  if (auto s = (*env)->Reset(seed++, &ts); !s) return FailBenchmark(state, s.error());
  int t = 0;
  for (; t < kWarmupSteps; ++t) {
    set_action(t);
    if (auto s = (*env)->Step(action, &ts); !s) return FailBenchmark(state, s.error());
  }
  int64_t control_steps = 0;
  int64_t frames = 0;
  for (auto _ : state) {
    if (ts.last()) {
      if (auto s = (*env)->Reset(seed++, &ts); !s) return FailBenchmark(state, s.error());
      t = 0;
    }
    set_action(t++);
    if (auto s = (*env)->Step(action, &ts); !s) return FailBenchmark(state, s.error());
    control_steps += ts.env_steps;
    ++frames;
    benchmark::DoNotOptimize(ts.reward);
  }
  state.SetItemsProcessed(count_frames ? frames : control_steps * substeps);
}

suites::EnvOptions PixelOptions(const std::string& setting, bool video) {
  suites::EnvOptions options;
  options.pixels = true;
  options.state = true;
  options.frame_stack = 3;
  options.action_repeat = 0;  // the task's pixel-benchmark default
  options.render = {setting, kSize, kSize};
  if (video) {
    // The fast pipeline with the natural-video distractor: floor hidden, skybox off, depth read
    // back and the current clip frame composited behind the robot. Clips are capped at 200
    // frames so the one-off decoding stays short; the per-frame cost does not depend on the cap.
    options.pipeline.distractor = categories::Distractor::kNaturalVideo;
    options.distractor.max_frames_per_clip = 200;
  }
  return options;
}

// --- bare loops -------------------------------------------------------------------------------

// A task's model and data, owned, stepped like the environment steps it but with nothing else:
// no action checks, rewards, observations, divergence checks or frame handling.
struct BareSim {
  std::unique_ptr<suites::dmc::DmcTaskDefinition> task;
  suites::mujoco::ModelPtr model;
  suites::mujoco::DataPtr data;
  int substeps = 1;                 // physics steps per control step
  int action_repeat = 1;            // control steps per agent step
  int agent_steps_per_episode = 1;  // as the environment's time limit gives them
  std::mt19937_64 rng;
  uint64_t seed = 0;

  static Result<BareSim> Make(const suites::ControlTask& entry) {
    BareSim sim;
    sim.task = entry.make();
    auto model =
        suites::mujoco::LoadModelFromString(sim.task->ModelXml(), std::string(entry.name) + ".xml");
    EH_TRY(model);
    sim.model = std::move(*model);
    EH_TRY(sim.task->Bind(*sim.model));
    auto data = suites::mujoco::MakeData(*sim.model);
    EH_TRY(data);
    sim.data = std::move(*data);
    const double control_dt = sim.task->control_timestep();
    sim.substeps = static_cast<int>(std::lround(control_dt / sim.model->opt.timestep));
    sim.action_repeat = sim.task->default_action_repeat();
    const long control_steps = std::lround(sim.task->time_limit() / control_dt);
    sim.agent_steps_per_episode =
        static_cast<int>((control_steps + sim.action_repeat - 1) / sim.action_repeat);
    sim.ResetEpisode();
    return sim;
  }

  // The task's own initial state (the same seeds as the environment loop), so both loops
  // simulate the same kind of motion; once per episode, like the environment's reset.
  void ResetEpisode() {
    mj_resetData(model.get(), data.get());
    mj_forward(model.get(), data.get());
    rng.seed(seed++);
    task->InitializeEpisode(model.get(), data.get(), &rng);
    mj_forward(model.get(), data.get());
  }

  // One agent step of physics: the clipped scripted action held for action_repeat × substeps
  // mj_step calls, with or without dm_control's trailing mj_step1 per control step.
  void AgentStep(int t, bool with_step1) {
    for (int i = 0; i < model->nu; ++i) data->ctrl[i] = std::clamp(ScriptedAction(t, i), -1.0, 1.0);
    for (int c = 0; c < action_repeat; ++c) {
      for (int s = 0; s < substeps; ++s) mj_step(model.get(), data.get());
      if (with_step1) mj_step1(model.get(), data.get());
    }
  }
};

// Physics steps per control step of `entry`, for counting the environment's items.
int Substeps(const suites::ControlTask& entry) {
  auto sim = BareSim::Make(entry);
  return sim ? sim->substeps : 1;
}

void RunBarePhysics(benchmark::State& state, const suites::ControlTask& entry, bool with_step1) {
  auto sim = BareSim::Make(entry);
  if (!sim) return FailBenchmark(state, sim.error());
  int t = 0;
  for (auto _ : state) {
    if (t == sim->agent_steps_per_episode) {
      sim->ResetEpisode();
      t = 0;
    }
    sim->AgentStep(t++, with_step1);
    benchmark::DoNotOptimize(sim->data->qpos[0]);
  }
  state.SetItemsProcessed(state.iterations() * sim->action_repeat * sim->substeps);
}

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
// With `video` the scene is the distractor's (floor hidden, skybox off), depth is read back too
// and the clip's next frame is copied into every pixel at the far plane, one clip frame per
// control step as the environment advances: the least any natural-video pipeline must do, so
// env-with-video against it is the whole pipeline's overhead (mask, copies, frame stack).
void RunBarePixels(benchmark::State& state, const suites::ControlTask& entry,
                   const std::string& setting, bool video) {
  auto sim = BareSim::Make(entry);
  if (!sim) return FailBenchmark(state, sim.error());
  auto settings = suites::render::LookupGlSettings(setting);
  if (!settings) return FailBenchmark(state, settings.error());
  std::unique_ptr<const suites::distractor::VideoLibrary> clips;
  if (video) {
    suites::distractor::HideFloorPlanes(sim->model.get());
    *settings = suites::distractor::DistractorGlSettings(*settings);
    auto library = suites::distractor::VideoLibrary::Load(PixelOptions(setting, true).distractor,
                                                          kSize, kSize);
    if (!library) return FailBenchmark(state, library.error());
    clips = std::move(*library);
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
    const size_t pixels = static_cast<size_t>(kSize) * kSize;
    std::vector<unsigned char> rgb(pixels * 3);
    std::vector<float> depth(video ? pixels : 0);
    const mjrRect viewport = {0, 0, kSize, kSize};
    int t = 0;
    int clip_frame = 0;
    auto agent_step = [&] {
      if (t == sim->agent_steps_per_episode) {
        sim->ResetEpisode();
        t = 0;
      }
      sim->AgentStep(t++, /*with_step1=*/false);
      mjv_updateScene(sim->model.get(), sim->data.get(), &gl.option, nullptr, &gl.camera, mjCAT_ALL,
                      &gl.scene);
      mjr_render(viewport, &gl.scene, &gl.context);
      mjr_readPixels(rgb.data(), video ? depth.data() : nullptr, viewport, &gl.context);
      if (video) {
        clip_frame = (clip_frame + sim->action_repeat) % clips->num_frames(0);
        const uint8_t* planes = clips->frame(0, clip_frame);  // R, G, B planes, rows top-down
        for (size_t i = 0; i < pixels; ++i) {
          if (depth[i] != 1.0f) continue;
          const size_t row = static_cast<size_t>(kSize - 1) - i / kSize;  // GL rows are bottom-up
          const size_t at = row * kSize + i % kSize;
          for (size_t c = 0; c < 3; ++c) rgb[3 * i + c] = planes[c * pixels + at];
        }
      }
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

// --- registration -----------------------------------------------------------------------------

// Benchmark names; the reporter looks rates up by the same names.
std::string Short(const std::string& task) {
  const auto slash = task.find('/');
  return slash == std::string::npos ? task : task.substr(slash + 1);
}
std::string EnvPixelsName(const std::string& task, const std::string& setting) {
  return "EnvPixels/" + Short(task) + "/" + setting;
}
std::string BarePixelsName(const std::string& task, const std::string& setting) {
  return "BarePixels/" + Short(task) + "/" + setting;
}
std::string EnvVideoName(const std::string& task, const std::string& setting) {
  return "EnvPixelsVideo/" + Short(task) + "/" + setting;
}
std::string BareVideoName(const std::string& task, const std::string& setting) {
  return "BarePixelsVideo/" + Short(task) + "/" + setting;
}

// `fixed_iterations` > 0 (from --eh_iterations) replaces the minimum time with a fixed count:
// for instruction counting under callgrind (benchmarks/instruction_ratios.sh), where a
// wall-clock minimum would mean nothing.
void Register(const std::string& name, std::function<void(benchmark::State&)> fn,
              int64_t fixed_iterations) {
  auto* b = benchmark::RegisterBenchmark(name.c_str(), std::move(fn))->UseRealTime();
  if (fixed_iterations > 0) {
    b->Iterations(fixed_iterations);
  } else {
    b->MinTime(kMinTime);
  }
}

void RegisterAll(int64_t fixed_iterations) {
  // State-only physics, cartpole: the environment against bare mj_step loops.
  const suites::ControlTask& cartpole = Tasks().front();
  const int cartpole_substeps = Substeps(cartpole);
  Register(
      "EnvStatePhysics/cartpole-swingup",
      [cartpole, cartpole_substeps](benchmark::State& s) {
        suites::EnvOptions options;
        options.pixels = false;
        options.state = true;
        options.action_repeat = 0;
        RunEnvironment(s, cartpole.name, options, /*count_frames=*/false, cartpole_substeps);
      },
      fixed_iterations);
  Register(
      "BareMjStep/cartpole-swingup",
      [cartpole](benchmark::State& s) { RunBarePhysics(s, cartpole, /*with_step1=*/false); },
      fixed_iterations);
  Register(
      "BareMjStepPlusStep1/cartpole-swingup",
      [cartpole](benchmark::State& s) { RunBarePhysics(s, cartpole, /*with_step1=*/true); },
      fixed_iterations);

  for (const suites::ControlTask& entry : Tasks()) {
    for (const std::string& setting : Settings()) {
      Register(
          EnvPixelsName(entry.name, setting),
          [entry, setting](benchmark::State& s) {
            RunEnvironment(s, entry.name, PixelOptions(setting, /*video=*/false),
                           /*count_frames=*/true, 1);
          },
          fixed_iterations);
      Register(
          BarePixelsName(entry.name, setting),
          [entry, setting](benchmark::State& s) {
            RunBarePixels(s, entry, setting, /*video=*/false);
          },
          fixed_iterations);
      Register(
          EnvVideoName(entry.name, setting),
          [entry, setting](benchmark::State& s) {
            RunEnvironment(s, entry.name, PixelOptions(setting, /*video=*/true),
                           /*count_frames=*/true, 1);
          },
          fixed_iterations);
      Register(
          BareVideoName(entry.name, setting),
          [entry, setting](benchmark::State& s) {
            RunBarePixels(s, entry, setting, /*video=*/true);
          },
          fixed_iterations);
    }
  }
}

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
    if (medians_.empty() && singles_.empty()) return;  // nothing ran (e.g. --benchmark_list_tests)
    const char* source = medians_.empty() ? "single runs" : "medians of repetitions";
    std::printf("\nstate-only physics, cartpole-swingup (physics steps/s, wall clock, %s):\n",
                source);
    Row("env vs bare mj_step", "EnvStatePhysics/cartpole-swingup", "BareMjStep/cartpole-swingup");
    Row("env vs bare mj_step+mj_step1", "EnvStatePhysics/cartpole-swingup",
        "BareMjStepPlusStep1/cartpole-swingup");

    // Pixel pipeline per task and setting. "video ratio" is the video env's frame rate over a
    // bare loop drawing the same floor-less, sky-less scene and compositing the same clip
    // (target >= 0.8); "vs env %" is the extra time per frame against the same setting's env
    // without distractor (which also draws floor and skybox).
    std::printf("\npixel steps/s (frames/s, %dx%d, frame stack 3, wall clock, %s):\n", kSize, kSize,
                source);
    std::printf("%-20s %-7s %10s %10s %7s %10s %10s %7s %9s\n", "task", "setting", "env f/s",
                "bare f/s", "ratio", "video env", "video bare", "v ratio", "vs env %");
    for (const suites::ControlTask& entry : Tasks()) {
      for (const std::string& setting : Settings()) {
        const double env = Rate(EnvPixelsName(entry.name, setting));
        const double bare = Rate(BarePixelsName(entry.name, setting));
        std::printf("%-20s %-7s %s %s %s", Short(entry.name).c_str(), setting.c_str(),
                    Num(env).c_str(), Num(bare).c_str(), Ratio(env, bare).c_str());
        const double venv = Rate(EnvVideoName(entry.name, setting));
        const double vbare = Rate(BareVideoName(entry.name, setting));
        std::printf(" %s %s %s %s\n", Num(venv).c_str(), Num(vbare).c_str(),
                    Ratio(venv, vbare).c_str(), Overhead(venv, env, 9).c_str());
      }
    }
  }

 private:
  // A value right-aligned in `width` columns with `decimals` decimals (and a sign if
  // `sign`), or "n/a" when it is not available.
  static std::string Cell(bool available, double value, int width, int decimals,
                          bool sign = false) {
    char buffer[32];
    if (!available) {
      std::snprintf(buffer, sizeof buffer, "%*s", width, "n/a");
    } else if (sign) {
      std::snprintf(buffer, sizeof buffer, "%+*.*f", width, decimals, value);
    } else {
      std::snprintf(buffer, sizeof buffer, "%*.*f", width, decimals, value);
    }
    return buffer;
  }
  static std::string Num(double rate) { return Cell(rate > 0.0, rate, 10, 1); }
  static std::string Ratio(double env, double bare) {
    return Cell(env > 0.0 && bare > 0.0, env / bare, 7, 3);
  }
  // Extra time per frame of the rate `with` over `without`, in percent (the targets' unit).
  static std::string Overhead(double with, double without, int width) {
    return Cell(with > 0.0 && without > 0.0, 100.0 * (without / with - 1.0), width, 1,
                /*sign=*/true);
  }

  void Row(const char* label, const std::string& env, const std::string& bare) const {
    const double e = Rate(env), b = Rate(bare);
    if (e <= 0.0 || b <= 0.0) {
      std::printf("  %-30s (not run)\n", label);
      return;
    }
    std::printf("  %-30s env %12.1f  bare %12.1f  ratio %.3f\n", label, e, b, e / b);
  }

  std::map<std::string, double> medians_;
  std::map<std::string, std::vector<double>> singles_;
};

}  // namespace
}  // namespace eh::bench

int main(int argc, char** argv) {
  // --eh_iterations=N is ours, not Google Benchmark's: take it out before the library parses.
  std::vector<char*> own(argv, argv + argc);
  const std::string kIterationsFlag = "--eh_iterations=";
  int64_t fixed_iterations = 0;
  for (auto it = own.begin() + 1; it != own.end();) {
    if (std::string(*it).rfind(kIterationsFlag, 0) == 0) {
      fixed_iterations = std::atoll(*it + kIterationsFlag.size());
      it = own.erase(it);
    } else {
      ++it;
    }
  }
  argc = static_cast<int>(own.size());
  argv = own.data();
  // This program does not sit beside the video decoder module: point the loader at the build's
  // copy unless the caller chose one.
  setenv("EVALHARNESS_VIDEO_MODULE", EVALHARNESS_VIDEO_MODULE_PATH, 0);
  eh::bench::RegisterAll(fixed_iterations);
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
