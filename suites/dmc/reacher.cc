#include "suites/dmc/reacher.h"

#include <cmath>
#include <random>
#include <string>

#include "suites/dmc/common_look.h"

namespace eh::suites::dmc {
namespace {

constexpr double kPi = 3.14159265358979323846;

// The easy task's target radius; the reward's reach is this plus the finger's radius.
constexpr double kTargetSize = 0.05;
constexpr double kFingerSize = 0.01;

// This project's model of the reacher, from the published task facts: contacts off, 20 ms steps,
// a planar arm in a .3 x .3 arena whose links (.12 and .1 long, radius .01) turn about z with
// damping .01 and gear-.05 motors; the shoulder is unlimited, the wrist limited to ±160°; the
// fingertip sphere sits .12 beyond the wrist. The target is a mocap body so that its per-episode
// position lives in mjData (the model stays untouched and qpos keeps the arm's 2 dofs only).
// Camera 0 looks straight down from .75 m.
constexpr const char* kReacherBody = R"(
  <option timestep="0.02">
    <flag contact="disable"/>
  </option>
  <default>
    <joint type="hinge" axis="0 0 1" damping=".01"/>
    <motor gear=".05" ctrllimited="true" ctrlrange="-1 1"/>
  </default>
  <worldbody>
    <light name="overhead" pos="0 0 1" dir="0 0 -1"/>
    <camera name="top" pos="0 0 .75"/>
    <geom name="floor" type="plane" size=".3 .3 .1" material="grid"/>
    <geom name="border_east" type="box" pos=".3 0 .02" size=".005 .3 .02" material="decoration"/>
    <geom name="border_west" type="box" pos="-.3 0 .02" size=".005 .3 .02" material="decoration"/>
    <geom name="border_north" type="box" pos="0 .3 .02" size=".3 .005 .02" material="decoration"/>
    <geom name="border_south" type="box" pos="0 -.3 .02" size=".3 .005 .02" material="decoration"/>
    <geom name="base" type="cylinder" fromto="0 0 0 0 0 .02" size=".011" material="decoration"/>
    <body name="upper_arm" pos="0 0 .01">
      <joint name="shoulder"/>
      <geom name="upper_arm" type="capsule" fromto="0 0 0 .12 0 0" size=".01" material="self"/>
      <body name="forearm" pos=".12 0 0">
        <joint name="wrist" limited="true" range="-160 160"/>
        <geom name="forearm" type="capsule" fromto="0 0 0 .1 0 0" size=".01" material="self"/>
        <body name="fingertip" pos=".12 0 0">
          <geom name="finger" type="sphere" size=".01" material="effector"/>
        </body>
      </body>
    </body>
    <body name="target" mocap="true" pos="0 0 .01">
      <geom name="target" type="sphere" size=".05" material="target" contype="0"
            conaffinity="0"/>
    </body>
  </worldbody>
  <actuator>
    <motor name="shoulder" joint="shoulder"/>
    <motor name="wrist" joint="wrist"/>
  </actuator>
)";

class ReacherEasy final : public DmcTaskDefinition {
 public:
  std::string name() const override { return kReacherEasyName; }
  std::string ModelXml() const override { return WithCommonLook("reacher", kReacherBody); }
  double control_timestep() const override { return 0.02; }
  double time_limit() const override { return 20.0; }
  int default_action_repeat() const override { return 4; }
  int state_dim() const override { return 6; }

  Status Bind(const mjModel& m) override {
    const int shoulder = mj_name2id(&m, mjOBJ_JOINT, "shoulder");
    const int wrist = mj_name2id(&m, mjOBJ_JOINT, "wrist");
    finger_geom_ = mj_name2id(&m, mjOBJ_GEOM, "finger");
    target_geom_ = mj_name2id(&m, mjOBJ_GEOM, "target");
    const int target_body = mj_name2id(&m, mjOBJ_BODY, "target");
    if (shoulder < 0 || wrist < 0 || finger_geom_ < 0 || target_geom_ < 0 || target_body < 0 ||
        m.body_mocapid[target_body] < 0 || m.nq != 2 || m.nu != 2) {
      return Fail(ErrorCode::kSimulation,
                  "reacher model needs hinges 'shoulder' and 'wrist', geoms 'finger' and "
                  "'target', a mocap body 'target' and 2 actuators");
    }
    shoulder_qpos_ = m.jnt_qposadr[shoulder];
    wrist_qpos_ = m.jnt_qposadr[wrist];
    wrist_low_ = m.jnt_range[2 * wrist];
    wrist_high_ = m.jnt_range[2 * wrist + 1];
    target_mocap_ = m.body_mocapid[target_body];
    return {};
  }

  void InitializeEpisode(const mjModel& /*m*/, mjData* d, std::mt19937_64* rng) override {
    // dm_control's order: randomise the joints (unlimited shoulder in (-π, π), limited wrist in
    // its range), then draw the target's polar position; the target keeps its height.
    std::uniform_real_distribution<double> unlimited(-kPi, kPi);
    std::uniform_real_distribution<double> wrist(wrist_low_, wrist_high_);
    d->qpos[shoulder_qpos_] = unlimited(*rng);
    d->qpos[wrist_qpos_] = wrist(*rng);
    std::uniform_real_distribution<double> angle_dist(0.0, 2.0 * kPi);
    std::uniform_real_distribution<double> radius_dist(0.05, 0.20);
    const double angle = angle_dist(*rng);
    const double radius = radius_dist(*rng);
    d->mocap_pos[3 * target_mocap_ + 0] = radius * std::sin(angle);
    d->mocap_pos[3 * target_mocap_ + 1] = radius * std::cos(angle);
  }

  void Observe(const mjModel& m, const mjData& d, double* out) const override {
    // Joint angles, the planar vector from the finger to the target (dm_control's to_target,
    // target minus finger), then the joint velocities.
    out[0] = d.qpos[0];
    out[1] = d.qpos[1];
    out[2] = d.geom_xpos[3 * target_geom_ + 0] - d.geom_xpos[3 * finger_geom_ + 0];
    out[3] = d.geom_xpos[3 * target_geom_ + 1] - d.geom_xpos[3 * finger_geom_ + 1];
    for (int i = 0; i < m.nv; ++i) out[4 + i] = d.qvel[i];
  }

  double Reward(const mjModel& /*m*/, const mjData& d) const override {
    // tolerance(distance, bounds (0, target + finger radius), margin 0): a step function.
    const double dx = d.geom_xpos[3 * target_geom_ + 0] - d.geom_xpos[3 * finger_geom_ + 0];
    const double dy = d.geom_xpos[3 * target_geom_ + 1] - d.geom_xpos[3 * finger_geom_ + 1];
    return std::sqrt(dx * dx + dy * dy) <= kTargetSize + kFingerSize ? 1.0 : 0.0;
  }

 private:
  int shoulder_qpos_ = -1;
  int wrist_qpos_ = -1;
  double wrist_low_ = 0.0;
  double wrist_high_ = 0.0;
  int finger_geom_ = -1;
  int target_geom_ = -1;
  int target_mocap_ = -1;
};

}  // namespace

std::unique_ptr<DmcTaskDefinition> MakeReacherEasy() { return std::make_unique<ReacherEasy>(); }

}  // namespace eh::suites::dmc
