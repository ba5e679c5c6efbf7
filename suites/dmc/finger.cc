#include "suites/dmc/finger.h"

#include <array>
#include <cmath>
#include <random>
#include <string>

#include "suites/dmc/common_look.h"

namespace eh::suites::dmc {
namespace {

constexpr double kPi = 3.14159265358979323846;

// Spinning at least this fast in the negative hinge direction earns the reward (rad/s).
constexpr double kSpinVelocity = 15.0;

// dm_control gives up on finding a contact-free start after this many draws.
constexpr int kMaxInitAttempts = 1000;

// This project's model of the finger, from the published task facts: no gravity, elliptic
// friction cones, 10 ms steps, 200 solver iterations and soft contacts (solimp 0 .9 .01, so a
// light touch barely pushes). A planar two-link finger (proximal ±110° about a reference of
// −90°, so qpos 0 points it at the spinner; distal ±110°; damping 2.5; motor gears 30 and 15)
// carries two touch sites on its tip. The spinner is a hinge body of two capsules (radius .04,
// half-length .09) with friction loss .1. dm_control's model says damping .5 but its spin task
// sets the hinge damping to .03 before every episode, so .5 never acts: the model carries .03.
// The tip site on the spinner encodes its angle for the observation. Camera 0 looks at the
// spinner from (0, −1, .8).
constexpr const char* kFingerBody = R"(
  <option timestep="0.01" cone="elliptic" iterations="200">
    <flag gravity="disable"/>
  </option>
  <default>
    <geom solimp="0 .9 .01" solref=".02 1"/>
    <joint type="hinge" axis="0 -1 0"/>
    <motor ctrllimited="true" ctrlrange="-1 1"/>
    <default class="finger">
      <joint damping="2.5" limited="true" range="-110 110"/>
      <site type="ellipsoid" size=".025 .03 .025" group="3" rgba=".5 .5 .5 .3"/>
    </default>
  </default>
  <worldbody>
    <light name="front" pos="0 -.5 2" dir="0 .25 -1"/>
    <camera name="front" pos="0 -1 .8" xyaxes="1 0 0 0 .5 1"/>
    <geom name="floor" type="plane" size=".6 .2 .1" material="grid"/>
    <body name="proximal" pos="-.2 0 .4" childclass="finger">
      <joint name="proximal" ref="-90"/>
      <geom name="proximal_axle" type="cylinder" fromto="0 -.033 0 0 .033 0" size=".034"
            material="decoration" contype="0" conaffinity="0"/>
      <geom name="proximal" type="capsule" fromto="0 0 0 0 0 -.17" size=".03" material="self"/>
      <body name="distal" pos="0 0 -.18">
        <joint name="distal"/>
        <geom name="distal" type="capsule" fromto="0 0 0 0 0 -.16" size=".028" material="self"
              contype="0" conaffinity="0"/>
        <geom name="fingertip" type="capsule" fromto="0 0 -.13 0 0 -.161" size=".03"
              material="effector"/>
        <site name="touchtop" pos=".01 0 -.17"/>
        <site name="touchbottom" pos="-.01 0 -.17"/>
      </body>
    </body>
    <body name="spinner" pos=".2 0 .4">
      <joint name="hinge" frictionloss=".1" damping=".03"/>
      <geom name="spinner_left" type="capsule" pos="-.02 0 0" size=".04 .09" material="self"/>
      <geom name="spinner_right" type="capsule" pos=".02 0 0" size=".04 .09" material="self"/>
      <geom name="spinner_axle" type="cylinder" fromto="0 -.045 0 0 .045 0" size=".02"
            material="decoration" contype="0" conaffinity="0"/>
      <site name="tip" type="sphere" pos="0 0 .13" size=".02" rgba="0 0 0 0"/>
    </body>
  </worldbody>
  <actuator>
    <motor name="proximal" joint="proximal" gear="30"/>
    <motor name="distal" joint="distal" gear="15"/>
  </actuator>
  <sensor>
    <touch name="touchtop" site="touchtop"/>
    <touch name="touchbottom" site="touchbottom"/>
  </sensor>
)";

class FingerSpin final : public DmcTaskDefinition {
 public:
  std::string name() const override { return kFingerSpinName; }
  std::string ModelXml() const override { return WithCommonLook("finger", kFingerBody); }
  double control_timestep() const override { return 0.02; }
  double time_limit() const override { return 20.0; }
  int default_action_repeat() const override { return 2; }
  int state_dim() const override { return 9; }

  Status Bind(const mjModel& m) override {
    const int proximal = mj_name2id(&m, mjOBJ_JOINT, "proximal");
    const int distal = mj_name2id(&m, mjOBJ_JOINT, "distal");
    const int hinge = mj_name2id(&m, mjOBJ_JOINT, "hinge");
    spinner_body_ = mj_name2id(&m, mjOBJ_BODY, "spinner");
    tip_site_ = mj_name2id(&m, mjOBJ_SITE, "tip");
    const int touchtop = mj_name2id(&m, mjOBJ_SENSOR, "touchtop");
    const int touchbottom = mj_name2id(&m, mjOBJ_SENSOR, "touchbottom");
    if (proximal < 0 || distal < 0 || hinge < 0 || spinner_body_ < 0 || tip_site_ < 0 ||
        touchtop < 0 || touchbottom < 0 || m.nu != 2) {
      return Fail(ErrorCode::kSimulation,
                  "finger model needs joints 'proximal', 'distal' and 'hinge', body 'spinner', "
                  "site 'tip', touch sensors 'touchtop' and 'touchbottom' and 2 actuators");
    }
    joints_ = {proximal, distal, hinge};
    for (int i = 0; i < 3; ++i) {
      qpos_[i] = m.jnt_qposadr[joints_[i]];
      dof_[i] = m.jnt_dofadr[joints_[i]];
    }
    touch_adr_[0] = m.sensor_adr[touchtop];
    touch_adr_[1] = m.sensor_adr[touchbottom];
    return {};
  }

  void InitializeEpisode(const mjModel& m, mjData* d, std::mt19937_64* rng) override {
    // Randomise all three joints (limited ones in their range, the unlimited hinge in (-π, π))
    // until the finger does not touch the spinner; a forward pass finds the contacts. The
    // control is still zero after mj_resetData, so actuation plays no part here.
    std::uniform_real_distribution<double> unit(0.0, 1.0);
    for (int attempt = 0; attempt < kMaxInitAttempts; ++attempt) {
      for (int i = 0; i < 3; ++i) {
        const int j = joints_[i];
        const double low = m.jnt_limited[j] ? m.jnt_range[2 * j] : -kPi;
        const double high = m.jnt_limited[j] ? m.jnt_range[2 * j + 1] : kPi;
        d->qpos[qpos_[i]] = low + (high - low) * unit(*rng);
      }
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
  std::array<int, 3> joints_{-1, -1, -1};  ///< proximal, distal, hinge
  std::array<int, 3> qpos_{-1, -1, -1};
  std::array<int, 3> dof_{-1, -1, -1};
  std::array<int, 2> touch_adr_{-1, -1};
  int spinner_body_ = -1;
  int tip_site_ = -1;
};

}  // namespace

std::unique_ptr<DmcTaskDefinition> MakeFingerSpin() { return std::make_unique<FingerSpin>(); }

}  // namespace eh::suites::dmc
