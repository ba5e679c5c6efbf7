#include "suites/dmc/reacher.h"

#include <cmath>
#include <random>
#include <string>

#include "suites/dmc/common_look.h"
#include "suites/dmc/randomise.h"

namespace eh::suites::dmc {
namespace {

constexpr double kPi = 3.14159265358979323846;

// The easy task's target radius (dm_control's _BIG_TARGET), written into the model each episode.
constexpr double kTargetSize = 0.05;

// The two-link planar reacher as MJCF. It follows dm_control's reacher.xml
// (google-deepmind/dm_control, dm_control/suite/reacher.xml) in every compiled quantity, names
// included, as tests/suites/dmc/conformance_test.cc checks.
//  - Contacts are off, so the walls (planes standing on edge), the base cylinder and the target
//    only show; the arm passes through them.
//  - The shoulder turns freely, the wrist is limited to ±160°; both hinges are about z with
//    damping .01 and gear-.05 motors (set once in the defaults).
//  - The fingertip body sits .12 beyond the wrist (the hand's capsule is only .1 long) and
//    carries the tracking camera "hand".
//  - The target is a plain world geom: each episode moves it by editing the model's geom_pos,
//    as dm_control does, so qpos keeps the arm's two angles only.
//  - Camera 0 ("fixed") looks straight down from .75 m.
constexpr const char* kReacherBody = R"(
  <option timestep="0.02">
    <flag contact="disable"/>
  </option>
  <default>
    <joint type="hinge" axis="0 0 1" damping=".01"/>
    <motor gear=".05" ctrllimited="true" ctrlrange="-1 1"/>
  </default>
  <worldbody>
    <light name="light" pos="0 0 1"/>
    <camera name="fixed" pos="0 0 .75"/>
    <geom name="ground" type="plane" size=".3 .3 10" material="grid"/>
    <!-- The arena's border: each wall a plane facing inwards, 2 cm high. -->
    <geom name="wall_x" type="plane" pos="-.3 0 .02" zaxis="1 0 0" size=".02 .3 .02"
          material="decoration"/>
    <geom name="wall_y" type="plane" pos="0 -.3 .02" zaxis="0 1 0" size=".3 .02 .02"
          material="decoration"/>
    <geom name="wall_neg_x" type="plane" pos=".3 0 .02" zaxis="-1 0 0" size=".02 .3 .02"
          material="decoration"/>
    <geom name="wall_neg_y" type="plane" pos="0 .3 .02" zaxis="0 -1 0" size=".3 .02 .02"
          material="decoration"/>
    <geom name="root" type="cylinder" fromto="0 0 0 0 0 .02" size=".011" material="decoration"/>
    <body name="arm" pos="0 0 .01">
      <geom name="arm" type="capsule" fromto="0 0 0 .12 0 0" size=".01" material="self"/>
      <joint name="shoulder"/>
      <body name="hand" pos=".12 0 0">
        <geom name="hand" type="capsule" fromto="0 0 0 .1 0 0" size=".01" material="self"/>
        <joint name="wrist" limited="true" range="-160 160"/>
        <body name="finger" pos=".12 0 0">
          <camera name="hand" pos="0 0 .2" mode="track"/>
          <geom name="finger" type="sphere" size=".01" material="effector"/>
        </body>
      </body>
    </body>
    <geom name="target" type="sphere" pos="0 0 .01" size=".05" material="target"/>
  </worldbody>
  <actuator>
    <motor name="shoulder" joint="shoulder"/>
    <motor name="wrist" joint="wrist"/>
  </actuator>
)";

class ReacherEasy final : public DmcTaskDefinition {
 public:
  ReacherEasy()
      : DmcTaskDefinition({kReacherEasyName, /*control_timestep=*/0.02, /*time_limit=*/20.0,
                           /*default_action_repeat=*/4, /*state_dim=*/6}) {}
  std::string ModelXml() const override { return WithCommonLook("reacher", kReacherBody); }

  Status Bind(const mjModel& m) override {
    finger_geom_ = mj_name2id(&m, mjOBJ_GEOM, "finger");
    target_geom_ = mj_name2id(&m, mjOBJ_GEOM, "target");
    if (mj_name2id(&m, mjOBJ_JOINT, "shoulder") < 0 || mj_name2id(&m, mjOBJ_JOINT, "wrist") < 0 ||
        finger_geom_ < 0 || target_geom_ < 0 || m.geom_bodyid[target_geom_] != 0 || m.nq != 2 ||
        m.nu != 2) {
      return Fail(ErrorCode::kSimulation,
                  "reacher model needs hinges 'shoulder' and 'wrist', geom 'finger' and a world "
                  "geom 'target', 2 dofs and 2 actuators");
    }
    return {};
  }

  void InitializeEpisode(mjModel* model, mjData* d, std::mt19937_64* rng) override {
    const mjModel& m = *model;
    // dm_control's order: the target's size, the joints (unlimited shoulder in (-π, π), limited
    // wrist in its range), then the target's polar position; the target keeps its height.
    // The target is part of the model, as in dm_control, so its size and place go into the
    // environment's own model copy.
    model->geom_size[3 * target_geom_] = kTargetSize;
    RandomiseLimitedAndRotationalJoints(m, d, rng);
    std::uniform_real_distribution<double> angle_dist(0.0, 2.0 * kPi);
    std::uniform_real_distribution<double> radius_dist(0.05, 0.20);
    const double angle = angle_dist(*rng);
    const double radius = radius_dist(*rng);
    model->geom_pos[3 * target_geom_ + 0] = radius * std::sin(angle);
    model->geom_pos[3 * target_geom_ + 1] = radius * std::cos(angle);
  }

  void Observe(const mjModel& m, const mjData& d, double* out) const override {
    // Joint angles, the planar vector from the finger to the target (dm_control's to_target,
    // target minus finger), then the joint velocities.
    for (int i = 0; i < m.nq; ++i) out[i] = d.qpos[i];
    out[2] = d.geom_xpos[3 * target_geom_ + 0] - d.geom_xpos[3 * finger_geom_ + 0];
    out[3] = d.geom_xpos[3 * target_geom_ + 1] - d.geom_xpos[3 * finger_geom_ + 1];
    for (int i = 0; i < m.nv; ++i) out[4 + i] = d.qvel[i];
  }

  double Reward(const mjModel& m, const mjData& d) const override {
    // tolerance(distance, bounds (0, target radius + finger radius), margin 0): a step function.
    // The radii are the model's, as dm_control reads them.
    const double radii = m.geom_size[3 * target_geom_] + m.geom_size[3 * finger_geom_];
    const double dx = d.geom_xpos[3 * target_geom_ + 0] - d.geom_xpos[3 * finger_geom_ + 0];
    const double dy = d.geom_xpos[3 * target_geom_ + 1] - d.geom_xpos[3 * finger_geom_ + 1];
    return std::sqrt(dx * dx + dy * dy) <= radii ? 1.0 : 0.0;
  }

 private:
  int finger_geom_ = -1;
  int target_geom_ = -1;
};

}  // namespace

std::unique_ptr<DmcTaskDefinition> MakeReacherEasy() { return std::make_unique<ReacherEasy>(); }

}  // namespace eh::suites::dmc
