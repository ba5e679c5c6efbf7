#include "suites/dmc/cheetah.h"

#include <random>
#include <string>

#include "suites/dmc/common_look.h"
#include "suites/tolerance.h"

namespace eh::suites::dmc {
namespace {

// This project's model of the half-cheetah, from the published task facts: a 14 kg planar body
// (root slides x and z, root hinge about y, all three free of springs, damping and armature) with
// two three-joint legs whose hinges carry the task's ranges (degrees), spring stiffnesses,
// damping and armature .1; gears 120/90/60 (back) and 90/60/30 (front); robot friction .4 .1 .1.
// The limb shapes are this project's own capsules. Camera 0 follows the centre of mass from 3 m
// to the side, and a subtree-velocity sensor gives the speed the reward needs.
constexpr const char* kCheetahBody = R"(
  <compiler settotalmass="14"/>
  <option timestep="0.01"/>
  <default>
    <default class="leg">
      <joint type="hinge" axis="0 1 0" limited="true" armature=".1"/>
      <geom type="capsule" size=".046" contype="1" conaffinity="1" condim="3"
            friction=".4 .1 .1" material="self"/>
    </default>
    <default class="root">
      <joint limited="false" damping="0" armature="0" stiffness="0"/>
    </default>
    <motor ctrllimited="true" ctrlrange="-1 1"/>
  </default>
  <worldbody>
    <geom name="ground" type="plane" size="500 20 .2" material="grid"/>
    <body name="torso" pos="0 0 .7" childclass="leg">
      <light name="torso_light" pos="0 0 3" dir="0 0 -1" mode="trackcom"/>
      <camera name="side" pos="0 -3 0" xyaxes="1 0 0 0 0 1" mode="trackcom"/>
      <joint name="rootx" class="root" type="slide" axis="1 0 0"/>
      <joint name="rootz" class="root" type="slide" axis="0 0 1"/>
      <joint name="rooty" class="root" type="hinge" axis="0 1 0"/>
      <geom name="torso" fromto="-.52 0 0 .52 0 0"/>
      <geom name="head" fromto=".55 0 .05 .72 0 .2"/>
      <body name="bthigh" pos="-.5 0 0">
        <joint name="bthigh" range="-30 60" stiffness="240" damping="6"/>
        <geom name="bthigh" fromto="0 0 0 .18 0 -.24"/>
        <body name="bshin" pos=".18 0 -.24">
          <joint name="bshin" range="-50 50" stiffness="180" damping="4.5"/>
          <geom name="bshin" fromto="0 0 0 -.27 0 -.13" material="effector"/>
          <body name="bfoot" pos="-.27 0 -.13">
            <joint name="bfoot" range="-230 50" stiffness="120" damping="3"/>
            <geom name="bfoot" fromto="0 0 0 .05 0 -.18" material="effector"/>
          </body>
        </body>
      </body>
      <body name="fthigh" pos=".5 0 0">
        <joint name="fthigh" range="-57 .4" stiffness="180" damping="4.5"/>
        <geom name="fthigh" fromto="0 0 0 -.13 0 -.23"/>
        <body name="fshin" pos="-.13 0 -.23">
          <joint name="fshin" range="-70 50" stiffness="120" damping="3"/>
          <geom name="fshin" fromto="0 0 0 .12 0 -.19" material="effector"/>
          <body name="ffoot" pos=".12 0 -.19">
            <joint name="ffoot" range="-28 28" stiffness="60" damping="1.5"/>
            <geom name="ffoot" fromto="0 0 0 .04 0 -.12" material="effector"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <sensor>
    <subtreelinvel name="torso_subtreelinvel" body="torso"/>
  </sensor>
  <actuator>
    <motor name="bthigh" joint="bthigh" gear="120"/>
    <motor name="bshin" joint="bshin" gear="90"/>
    <motor name="bfoot" joint="bfoot" gear="60"/>
    <motor name="fthigh" joint="fthigh" gear="90"/>
    <motor name="fshin" joint="fshin" gear="60"/>
    <motor name="ffoot" joint="ffoot" gear="30"/>
  </actuator>
)";

// The running speed at which the reward saturates (dm_control's _RUN_SPEED).
constexpr double kRunSpeed = 10.0;

// tol(v, (10, inf), margin 10, linear, 0): equals clip(v / 10, 0, 1).
constexpr ToleranceParams kRunning{kRunSpeed, kInfinity, kRunSpeed, Sigmoid::kLinear, 0.0};

// Physics steps the initial pose settles for before the episode starts (dm_control's choice).
constexpr int kSettleSteps = 200;

class CheetahRun final : public DmcTaskDefinition {
 public:
  std::string name() const override { return kCheetahRunName; }
  std::string ModelXml() const override { return WithCommonLook("cheetah", kCheetahBody); }
  double control_timestep() const override { return 0.01; }
  double time_limit() const override { return 10.0; }
  int default_action_repeat() const override { return 4; }
  int state_dim() const override { return 17; }

  Status Bind(const mjModel& m) override {
    const int sensor = mj_name2id(&m, mjOBJ_SENSOR, "torso_subtreelinvel");
    // The observation slices qpos and qvel by index, which needs one coordinate per joint.
    if (sensor < 0 || m.nq != 9 || m.nv != 9 || m.njnt != 9 || m.nu != 6) {
      return Fail(ErrorCode::kSimulation,
                  "cheetah model needs 9 one-dof joints, 6 actuators and the sensor "
                  "'torso_subtreelinvel'");
    }
    speed_adr_ = m.sensor_adr[sensor];
    return {};
  }

  void InitializeEpisode(const mjModel& m, mjData* d, std::mt19937_64* rng) override {
    // Every limited joint (the six leg hinges) uniformly within its range, in joint order.
    for (int j = 0; j < m.njnt; ++j) {
      if (!m.jnt_limited[j]) continue;
      std::uniform_real_distribution<double> uniform(m.jnt_range[2 * j], m.jnt_range[2 * j + 1]);
      d->qpos[m.jnt_qposadr[j]] = uniform(*rng);
    }
    // Let the random pose fall and settle under zero control so episodes start on the ground;
    // the settling does not count towards the episode clock.
    for (int i = 0; i < kSettleSteps; ++i) mj_step(&m, d);
    d->time = 0.0;
  }

  void Observe(const mjModel& m, const mjData& d, double* out) const override {
    // Positions without the root x (the task must not depend on where the cheetah is), then all
    // velocities.
    for (int i = 1; i < m.nq; ++i) *out++ = d.qpos[i];
    for (int i = 0; i < m.nv; ++i) *out++ = d.qvel[i];
  }

  double Reward(const mjModel& /*m*/, const mjData& d) const override {
    return Tolerance(d.sensordata[speed_adr_], kRunning);
  }

 private:
  int speed_adr_ = -1;
};

}  // namespace

std::unique_ptr<DmcTaskDefinition> MakeCheetahRun() { return std::make_unique<CheetahRun>(); }

}  // namespace eh::suites::dmc
