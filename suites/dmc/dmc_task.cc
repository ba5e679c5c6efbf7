#include "suites/dmc/dmc_task.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "suites/camera/centring.h"
#include "suites/distractor/compositing.h"
#include "suites/env_options.h"
#include "suites/mujoco/error_trap.h"

namespace eh::suites::dmc {
namespace {

// Every control-suite action is a box in [-1, 1]^nu (the actuators' gears carry the scale).
constexpr double kActionLow = -1.0;
constexpr double kActionHigh = 1.0;

}  // namespace

Result<std::unique_ptr<DmcTask>> DmcTask::Create(std::unique_ptr<DmcTaskDefinition> task,
                                                 const EnvOptions& options) {
  if (task == nullptr) return Fail(ErrorCode::kInternal, "DmcTask::Create: no task definition");
  EH_TRY(ValidateEnvOptions(options));
  const std::string name = task->name();

  std::unique_ptr<DmcTask> env(new DmcTask(std::move(task), options));
  auto settings = render::LookupGlSettings(options.render.name);
  EH_TRY(settings);

  auto model = mujoco::LoadModelFromString(env->task_->ModelXml(), name + ".xml");
  if (!model) return tl::unexpected(WithContext(model.error(), name));
  env->model_ = std::move(*model);
  const mjModel& m = *env->model_;
  if (auto status = env->task_->Bind(m); !status) {
    return tl::unexpected(WithContext(status.error(), name));
  }
  auto data = mujoco::MakeData(m);
  if (!data) return tl::unexpected(WithContext(data.error(), name));
  env->data_ = std::move(*data);

  const double control_dt = env->task_->control_timestep();
  env->substeps_ = static_cast<int>(std::lround(control_dt / m.opt.timestep));
  const long max_steps = std::lround(env->task_->time_limit() / control_dt);
  if (env->substeps_ < 1 || max_steps < 1) {
    return Fail(ErrorCode::kInternal, name + ": control timestep " + std::to_string(control_dt) +
                                          " does not fit the model timestep " +
                                          std::to_string(m.opt.timestep));
  }

  EnvSpec& spec = env->spec_;
  spec.task = name;
  spec.max_env_steps = static_cast<int>(max_steps);
  spec.action_repeat =
      options.action_repeat > 0 ? options.action_repeat : env->task_->default_action_repeat();
  spec.action.type = categories::ActionType::kContinuous;
  spec.action.dim = m.nu;
  spec.action.low.assign(static_cast<size_t>(m.nu), kActionLow);
  spec.action.high.assign(static_cast<size_t>(m.nu), kActionHigh);
  spec.action.num_actions = 0;
  ObservationSpec& obs = spec.observation;
  obs.has_pixels = options.pixels;
  obs.frame_stack = options.pixels ? options.frame_stack : 0;
  obs.channels = options.pixels ? 3 * options.frame_stack : 0;
  obs.height = options.pixels ? options.render.height : 0;
  obs.width = options.pixels ? options.render.width : 0;
  obs.state_dim = options.state ? env->task_->state_dim() : 0;
  if (options.mask && !options.pixels) {
    return Fail(ErrorCode::kInvalidArgument,
                name + ": a relevance mask needs pixel observations (--observation pixels)");
  }
  obs.has_mask = options.mask;

  if (options.pixels) {
    // Camera and floor changes go into this environment's own model copy only.
    if (auto status = camera::ApplyCentring(options.pipeline.centring, options.render.width,
                                            options.render.height, env->model_.get());
        !status) {
      return tl::unexpected(WithContext(status.error(), name));
    }
    const bool video = options.pipeline.distractor == categories::Distractor::kNaturalVideo;
    if (video) {
      distractor::HideFloorPlanes(env->model_.get());
      *settings = distractor::DistractorGlSettings(*settings);
      auto library = distractor::VideoLibrary::Load(options.distractor, options.render.width,
                                                    options.render.height);
      if (!library) return tl::unexpected(WithContext(library.error(), name));
      env->video_library_ = std::move(*library);
      env->video_player_.emplace(env->video_library_.get());
      env->background_mask_.assign(
          static_cast<size_t>(options.render.width) * options.render.height, 0);
    }
    auto renderer = render::Renderer::Create(env->model_.get(), *settings, options.render.width,
                                             options.render.height);
    if (!renderer) return tl::unexpected(WithContext(renderer.error(), name));
    env->renderer_ = std::move(*renderer);
    env->frames_.emplace(options.frame_stack, env->renderer_->frame_bytes());
    if (options.mask) {
      const size_t pixels = static_cast<size_t>(options.render.width) * options.render.height;
      env->masks_.emplace(options.frame_stack, pixels);
      env->geom_ids_.resize(pixels);
    }
  }
  return env;
}

DmcTask::DmcTask(std::unique_ptr<DmcTaskDefinition> task, const EnvOptions& options)
    : task_(std::move(task)), pixels_(options.pixels), state_(options.state) {}

// Members go in reverse order: frame stack, renderer (with its GL context), data, then model.
DmcTask::~DmcTask() = default;

void DmcTask::ForwardWithoutActuation() {
  const int saved = model_->opt.disableflags;
  model_->opt.disableflags |= mjDSBL_ACTUATION;
  mj_forward(model_.get(), data_.get());
  model_->opt.disableflags = saved;
}

void DmcTask::ControlStep() {
  const mjModel* m = model_.get();
  mjData* d = data_.get();
  // dm_control's legacy stepping. RK4: n whole steps, then mj_step1 so that xmat, sensors etc.
  // match the new qpos/qvel. Other integrators: the previous mj_step1 already ran the position
  // and velocity stages, so the first substep is completed with mj_step2 and the remaining n-1
  // are whole steps.
  if (m->opt.integrator == mjINT_RK4) {
    if (m->opt.enableflags & mjENBL_FWDINV) {
      mj_step(m, d);  // keeps mj_step's forward/inverse comparison
    } else {
      // mj_step with its position and velocity stages skipped: the previous mj_step1 (or the
      // reset's forward pass) computed them from this very qpos/qvel, so recomputing them would
      // give bit-identical values for ~15% of the step's cost. Same checks, same order.
      mj_checkPos(m, d);
      mj_checkVel(m, d);
      mj_forwardSkip(m, d, mjSTAGE_VEL, 0);
      mj_checkAcc(m, d);
      mj_RungeKutta(m, d, 4);
    }
    for (int i = 1; i < substeps_; ++i) mj_step(m, d);
  } else {
    mj_step2(m, d);
    for (int i = 1; i < substeps_; ++i) mj_step(m, d);
  }
  mj_step1(m, d);
}

Status DmcTask::CheckPhysics(const char* when) const {
  const mjData& d = *data_;
  for (const int w : {mjWARN_BADQPOS, mjWARN_BADQVEL, mjWARN_BADQACC}) {
    if (d.warning[w].number > 0) {
      std::string message = spec_.task + ": physics diverged " + when +
                            " (t=" + std::to_string(d.time) + ", env step " +
                            std::to_string(env_steps_) + ")";
      if (auto warning = mujoco::TrappedWarning()) message += ": " + *warning;
      return Fail(ErrorCode::kSimulation, message);
    }
  }
  return {};
}

Status DmcTask::Observe(bool first, TimeStep* out) {
  Observation& obs = out->observation;
  if (state_) {
    // resize() on an already sized vector neither allocates nor frees: TimeSteps are reused.
    obs.state.resize(static_cast<size_t>(spec_.observation.state_dim));
    task_->Observe(*model_, *data_, obs.state.data());
  } else {
    obs.state.clear();
  }
  if (pixels_) {
    uint8_t* slot = frames_->NextSlot();
    // The video goes in before the frame joins the stack, so the stack only ever holds
    // composited frames.
    Status status = video_player_
                        ? renderer_->RenderOverBackground(
                              *model_, data_.get(), render::ImageLayout::kChw,
                              video_player_->current(), slot, background_mask_.data())
                        : renderer_->Render(*model_, data_.get(), render::ImageLayout::kChw, slot);
    if (!status) return status;
    if (first) frames_->FillWithNewest();
    obs.pixels.resize(frames_->stacked_bytes());
    frames_->CopyTo(obs.pixels.data());
  } else {
    obs.pixels.clear();
  }
  if (masks_) {
    EH_TRY(RenderRelevanceMask(masks_->NextSlot()));
    if (first) masks_->FillWithNewest();
    obs.mask.resize(masks_->stacked_bytes());
    masks_->CopyTo(obs.mask.data());
  } else {
    obs.mask.clear();
  }
  return {};
}

Status DmcTask::Reset(uint64_t seed, TimeStep* out) {
  running_ = false;
  mujoco::ClearTrappedMessages();
  rng_.seed(seed);
  if (video_player_) video_player_->Reset(seed);
  mj_resetData(model_.get(), data_.get());
  ForwardWithoutActuation();
  task_->InitializeEpisode(model_.get(), data_.get(), &rng_);
  ForwardWithoutActuation();
  env_steps_ = 0;
  if (auto status = CheckPhysics("at reset"); !status) return status;

  out->type = StepType::kFirst;
  out->reward = 0.0;
  out->discount = 1.0;
  out->truncated = false;
  out->env_steps = 0;
  if (auto status = Observe(/*first=*/true, out); !status) return status;
  running_ = true;
  return {};
}

Status DmcTask::Step(const Action& action, TimeStep* out) {
  if (!running_) {
    return Fail(ErrorCode::kInternal,
                spec_.task + ": Step called without a running episode (call Reset first)");
  }
  const int nu = model_->nu;
  if (static_cast<int>(action.continuous.size()) != nu) {
    return Fail(ErrorCode::kAgent, spec_.task + ": action has " +
                                       std::to_string(action.continuous.size()) +
                                       " values, the task takes " + std::to_string(nu));
  }
  for (int i = 0; i < nu; ++i) {
    const double a = action.continuous[static_cast<size_t>(i)];
    // A NaN would pass through clipping and poison the state; reject it as the agent's fault.
    if (!std::isfinite(a)) {
      return Fail(ErrorCode::kAgent,
                  spec_.task + ": action value " + std::to_string(i) + " is not finite");
    }
    data_->ctrl[i] = std::clamp(a, kActionLow, kActionHigh);
  }

  double reward = 0.0;
  int consumed = 0;
  while (consumed < spec_.action_repeat && env_steps_ < spec_.max_env_steps) {
    ControlStep();
    ++env_steps_;
    ++consumed;
    // One video frame per control step, so with action repeat k the agent sees every k-th.
    if (video_player_) video_player_->Advance();
    if (auto status = CheckPhysics("while stepping"); !status) {
      running_ = false;
      return status;
    }
    reward += task_->Reward(*model_, *data_);
  }

  const bool last = env_steps_ >= spec_.max_env_steps;
  out->type = last ? StepType::kLast : StepType::kMid;
  out->reward = reward;
  out->discount = 1.0;  // no task terminates: the only end is the time limit
  out->truncated = last;
  out->env_steps = consumed;
  if (auto status = Observe(/*first=*/false, out); !status) {
    running_ = false;
    return status;
  }
  if (last) running_ = false;
  return {};
}

Status DmcTask::SetStateForTest(const std::vector<double>& qpos, const std::vector<double>& qvel) {
  if (!running_) return Fail(ErrorCode::kInternal, "SetStateForTest needs a running episode");
  if (static_cast<int>(qpos.size()) != model_->nq || static_cast<int>(qvel.size()) != model_->nv) {
    return Fail(ErrorCode::kInvalidArgument, "SetStateForTest: qpos needs " +
                                                 std::to_string(model_->nq) + " values, qvel " +
                                                 std::to_string(model_->nv));
  }
  std::copy(qpos.begin(), qpos.end(), data_->qpos);
  std::copy(qvel.begin(), qvel.end(), data_->qvel);
  ForwardWithoutActuation();
  return CheckPhysics("after setting the state");
}

Status DmcTask::RenderRelevanceMask(uint8_t* out) {
  EH_TRY(renderer_->RenderSegmentation(*model_, data_.get(), geom_ids_.data()));
  // The task's bodies are every body but the world's: the world body holds the floor, the rails
  // and other decor; nothing drawn (-1) and scene elements that are not geoms (-2) are not the
  // task's either.
  for (size_t i = 0; i < geom_ids_.size(); ++i) {
    const int g = geom_ids_[i];
    out[i] = g >= 0 && model_->geom_bodyid[g] > 0 ? 255 : 0;
  }
  return {};
}

Status DmcTask::RenderSegmentationMask(std::vector<int>* geom_ids) {
  if (!renderer_) return Fail(ErrorCode::kInternal, "RenderSegmentationMask needs pixels");
  geom_ids->resize(static_cast<size_t>(renderer_->width()) * renderer_->height());
  return renderer_->RenderSegmentation(*model_, data_.get(), geom_ids->data());
}

}  // namespace eh::suites::dmc
