#include "suites/dmc/finger.h"

#include <array>
#include <cmath>
#include <random>
#include <string>

#include "suites/dmc/common_look.h"
#include "suites/dmc/randomise.h"

namespace eh::suites::dmc {
namespace {

// Spinning at least this fast in the negative hinge direction earns the reward (rad/s).
constexpr double kSpinVelocity = 15.0;

// dm_control gives up on finding a contact-free start after this many draws.
constexpr int kMaxInitAttempts = 1000;

// What spin does to the model before every episode (dm_control's Spin.initialize_episode): the
// spinner's hinge gets much lighter damping than the model's .5, and the target and tip sites
// are made invisible (spin has no target; the tip only feeds the observation).
constexpr double kSpinHingeDamping = 0.03;

// The finger and spinner as MJCF. It follows dm_control's finger.xml (google-deepmind/dm_control,
// dm_control/suite/finger.xml) in every compiled quantity, names included, as
// tests/suites/dmc/conformance_test.cc checks.
//  - No gravity, elliptic friction cones, 10 ms steps with 200 solver iterations; every contact
//    is soft (solimp 0 .9 .01) so that a light touch barely pushes.
//  - The finger's two hinges (about -y, damped 2.5, limited to ±110°) carry a 30- and a 15-gear
//    motor. The proximal joint's reference is -90°, so qpos 0 points the finger along +x at
//    the spinner. The distal capsule does not collide; only the fingertip capsule touches.
//  - The touch sites on the fingertip are in group 3 (hidden by default).
//  - The spinner is two offset capsules on an unlimited hinge with friction loss .1; the model's
//    damping .5 is what turn uses, spin lowers it each episode (kSpinHingeDamping).
//  - The sensors are dm_control's: every finger observation can be read from them.
//  - Camera 0 ("cam0") looks at the scene from (0, -1, .8), tilted down.
constexpr const char* kFingerBody = R"(
  <option timestep="0.01" cone="elliptic" iterations="200">
    <flag gravity="disable"/>
  </option>
  <default>
    <geom solimp="0 .9 .01" solref=".02 1"/>
    <joint type="hinge" axis="0 -1 0"/>
    <motor ctrllimited="true" ctrlrange="-1 1"/>
    <default class="finger">
      <joint damping="2.5" limited="true"/>
      <site type="ellipsoid" size=".025 .03 .025" material="site" group="3"/>
    </default>
  </default>
  <worldbody>
    <light name="light" pos="0 0 2" directional="true" diffuse=".6 .6 .6" specular=".3 .3 .3"/>
    <geom name="ground" type="plane" size=".6 .2 10" material="grid"/>
    <camera name="cam0" pos="0 -1 .8" xyaxes="1 0 0 0 1 2"/>
    <camera name="cam1" pos="0 -1 .4" xyaxes="1 0 0 0 0 1"/>
    <body name="proximal" pos="-.2 0 .4" childclass="finger">
      <geom name="proximal_decoration" type="cylinder" fromto="0 -.033 0 0 .033 0" size=".034"
            material="decoration"/>
      <joint name="proximal" range="-110 110" ref="-90"/>
      <geom name="proximal" type="capsule" fromto="0 0 0 0 0 -.17" size=".03" material="self"/>
      <body name="distal" pos="0 0 -.18">
        <joint name="distal" range="-110 110"/>
        <geom name="distal" type="capsule" fromto="0 0 0 0 0 -.16" size=".028" material="self"
              contype="0" conaffinity="0"/>
        <geom name="fingertip" type="capsule" fromto="0 0 -.13 0 0 -.161" size=".03"
              material="effector"/>
        <site name="touchtop" pos=".01 0 -.17"/>
        <site name="touchbottom" pos="-.01 0 -.17"/>
      </body>
    </body>
    <body name="spinner" pos=".2 0 .4">
      <joint name="hinge" frictionloss=".1" damping=".5"/>
      <geom name="cap1" type="capsule" pos=".02 0 0" size=".04 .09" material="self"/>
      <geom name="cap2" type="capsule" pos="-.02 0 0" size=".04 .09" material="self"/>
      <!-- The tip site marks the spinner's angle: .13 up from the hinge at angle 0. -->
      <site name="tip" type="sphere" pos="0 0 .13" size=".02" material="target"/>
      <geom name="spinner_decoration" type="cylinder" fromto="0 -.045 0 0 .045 0" size=".02"
            material="decoration"/>
    </body>
    <site name="target" type="sphere" pos="0 0 .4" size=".03" material="target"/>
  </worldbody>
  <actuator>
    <motor name="proximal" joint="proximal" gear="30"/>
    <motor name="distal" joint="distal" gear="15"/>
  </actuator>
  <sensor>
    <jointpos name="proximal" joint="proximal"/>
    <jointpos name="distal" joint="distal"/>
    <jointvel name="proximal_velocity" joint="proximal"/>
    <jointvel name="distal_velocity" joint="distal"/>
    <jointvel name="hinge_velocity" joint="hinge"/>
    <framepos name="tip" objtype="site" objname="tip"/>
    <framepos name="target" objtype="site" objname="target"/>
    <framepos name="spinner" objtype="xbody" objname="spinner"/>
    <touch name="touchtop" site="touchtop"/>
    <touch name="touchbottom" site="touchbottom"/>
    <framepos name="touchtop_pos" objtype="site" objname="touchtop"/>
    <framepos name="touchbottom_pos" objtype="site" objname="touchbottom"/>
  </sensor>
)";

class FingerSpin final : public DmcTaskDefinition {
 public:
  FingerSpin()
      : DmcTaskDefinition({kFingerSpinName, /*control_timestep=*/0.02, /*time_limit=*/20.0,
                           /*default_action_repeat=*/2, /*state_dim=*/9}) {}
  std::string ModelXml() const override { return WithCommonLook("finger", kFingerBody); }

  Status Bind(const mjModel& m) override {
    const int proximal = mj_name2id(&m, mjOBJ_JOINT, "proximal");
    const int distal = mj_name2id(&m, mjOBJ_JOINT, "distal");
    const int hinge = mj_name2id(&m, mjOBJ_JOINT, "hinge");
    spinner_body_ = mj_name2id(&m, mjOBJ_BODY, "spinner");
    tip_site_ = mj_name2id(&m, mjOBJ_SITE, "tip");
    target_site_ = mj_name2id(&m, mjOBJ_SITE, "target");
    const int touchtop = mj_name2id(&m, mjOBJ_SENSOR, "touchtop");
    const int touchbottom = mj_name2id(&m, mjOBJ_SENSOR, "touchbottom");
    if (proximal < 0 || distal < 0 || hinge < 0 || spinner_body_ < 0 || tip_site_ < 0 ||
        target_site_ < 0 || touchtop < 0 || touchbottom < 0 || m.nu != 2) {
      return Fail(
          ErrorCode::kSimulation,
          "finger model needs joints 'proximal', 'distal' and 'hinge', body 'spinner', "
          "sites 'tip' and 'target', touch sensors 'touchtop' and 'touchbottom' and 2 actuators");
    }
    const std::array<int, 3> joints = {proximal, distal, hinge};
    for (int i = 0; i < 3; ++i) {
      qpos_[i] = m.jnt_qposadr[joints[i]];
      dof_[i] = m.jnt_dofadr[joints[i]];
    }
    touch_adr_[0] = m.sensor_adr[touchtop];
    touch_adr_[1] = m.sensor_adr[touchbottom];
    return {};
  }

  void InitializeEpisode(mjModel* model, mjData* d, std::mt19937_64* rng) override {
    const mjModel& m = *model;
    // dm_control's spin changes the model first (the environment's own copy).
    model->site_rgba[4 * target_site_ + 3] = 0.0f;
    model->site_rgba[4 * tip_site_ + 3] = 0.0f;
    model->dof_damping[dof_[2]] = kSpinHingeDamping;
    // Then all three joints are drawn (limited ones in their range, the unlimited hinge in
    // (-π, π)) until the finger does not touch the spinner; a forward pass finds the contacts.
    // The control is still zero after mj_resetData, so actuation plays no part here.
    for (int attempt = 0; attempt < kMaxInitAttempts; ++attempt) {
      RandomiseLimitedAndRotationalJoints(m, d, rng);
      mj_forward(&m, d);
      if (d->ncon == 0) return;
    }
  }

  void Observe(const mjModel& /*m*/, const mjData& d, double* out) const override {
    // The finger's two angles, the spinner's angle as its tip site's (x, z) relative to the
    // spinner (bounded, unlike the hinge angle), the three velocities, then log(1 + touch).
    out[0] = d.qpos[qpos_[0]];
    out[1] = d.qpos[qpos_[1]];
    out[2] = d.site_xpos[3 * tip_site_ + 0] - d.xpos[3 * spinner_body_ + 0];
    out[3] = d.site_xpos[3 * tip_site_ + 2] - d.xpos[3 * spinner_body_ + 2];
    for (int i = 0; i < 3; ++i) out[4 + i] = d.qvel[dof_[i]];
    out[7] = std::log1p(d.sensordata[touch_adr_[0]]);
    out[8] = std::log1p(d.sensordata[touch_adr_[1]]);
  }

  double Reward(const mjModel& /*m*/, const mjData& d) const override {
    return d.qvel[dof_[2]] <= -kSpinVelocity ? 1.0 : 0.0;
  }

 private:
  std::array<int, 3> qpos_{-1, -1, -1};
  std::array<int, 3> dof_{-1, -1, -1};
  std::array<int, 2> touch_adr_{-1, -1};
  int spinner_body_ = -1;
  int tip_site_ = -1;
  int target_site_ = -1;
};

}  // namespace

std::unique_ptr<DmcTaskDefinition> MakeFingerSpin() { return std::make_unique<FingerSpin>(); }

}  // namespace eh::suites::dmc
