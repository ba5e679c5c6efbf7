#include "suites/dmc/walker.h"

#include <random>
#include <string>

#include "suites/dmc/common_look.h"
#include "suites/dmc/randomise.h"
#include "suites/tolerance.h"

namespace eh::suites::dmc {
namespace {

// This project's model of the planar walker, from the published task facts: a capsule torso at
// z 1.3 on a planar root (slide z, slide x, hinge y; no damping or armature), two legs of hip
// (-20..100 deg), knee (-150..0) and ankle (-45..45) hinges with damping .1 and armature .01,
// robot friction .7, gears 100/50/20. The robot's geoms touch only the floor. Limb shapes are
// this project's own: thigh .45 m, leg .5 m and a foot whose sole rests on the floor at the
// initial pose. Camera 0 follows the centre of mass from 2 m to the side, tilted down 30 deg.
constexpr const char* kWalkerBody = R"(
  <option timestep="0.0025"/>
  <default>
    <default class="walker">
      <joint type="hinge" axis="0 1 0" limited="true" damping=".1" armature=".01"/>
      <geom type="capsule" contype="1" conaffinity="0" friction=".7 .1 .1" material="self"/>
    </default>
    <default class="root">
      <joint limited="false" damping="0" armature="0" stiffness="0"/>
    </default>
    <motor ctrllimited="true" ctrlrange="-1 1"/>
  </default>
  <worldbody>
    <geom name="floor" type="plane" size="200 20 .2" conaffinity="1" material="grid"/>
    <body name="torso" pos="0 0 1.3" childclass="walker">
      <light name="torso_light" pos="0 0 2" dir="0 0 -1" mode="trackcom"/>
      <camera name="side" pos="0 -2 .7" xyaxes="1 0 0 0 .5 .866" mode="trackcom"/>
      <joint name="rootz" class="root" type="slide" axis="0 0 1"/>
      <joint name="rootx" class="root" type="slide" axis="1 0 0"/>
      <joint name="rooty" class="root" type="hinge" axis="0 1 0"/>
      <geom name="torso" fromto="0 0 -.3 0 0 .3" size=".07"/>
      <body name="right_thigh" pos="0 -.05 -.3">
        <joint name="right_hip" range="-20 100"/>
        <geom name="right_thigh" fromto="0 0 0 0 0 -.45" size=".05"/>
        <body name="right_leg" pos="0 0 -.45">
          <joint name="right_knee" range="-150 0"/>
          <geom name="right_leg" fromto="0 0 0 0 0 -.5" size=".04"/>
          <body name="right_foot" pos="0 0 -.5">
            <joint name="right_ankle" range="-45 45"/>
            <geom name="right_foot" fromto="-.04 0 0 .16 0 0" size=".05"/>
          </body>
        </body>
      </body>
      <body name="left_thigh" pos="0 .05 -.3">
        <joint name="left_hip" range="-20 100"/>
        <geom name="left_thigh" fromto="0 0 0 0 0 -.45" size=".05" material="effector"/>
        <body name="left_leg" pos="0 0 -.45">
          <joint name="left_knee" range="-150 0"/>
          <geom name="left_leg" fromto="0 0 0 0 0 -.5" size=".04" material="effector"/>
          <body name="left_foot" pos="0 0 -.5">
            <joint name="left_ankle" range="-45 45"/>
            <geom name="left_foot" fromto="-.04 0 0 .16 0 0" size=".05" material="effector"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <sensor>
    <subtreelinvel name="torso_subtreelinvel" body="torso"/>
  </sensor>
  <actuator>
    <motor name="right_hip" joint="right_hip" gear="100"/>
    <motor name="right_knee" joint="right_knee" gear="50"/>
    <motor name="right_ankle" joint="right_ankle" gear="20"/>
    <motor name="left_hip" joint="left_hip" gear="100"/>
    <motor name="left_knee" joint="left_knee" gear="50"/>
    <motor name="left_ankle" joint="left_ankle" gear="20"/>
  </actuator>
)";

// Torso height counted as standing, and the walking speed (dm_control's _STAND_HEIGHT and
// _WALK_SPEED); the margins are half of each, as there.
constexpr double kStandHeight = 1.2;
constexpr double kWalkSpeed = 1.0;
constexpr ToleranceParams kStanding{kStandHeight, kInfinity, kStandHeight / 2, Sigmoid::kGaussian,
                                    0.1};
constexpr ToleranceParams kMoving{kWalkSpeed, kInfinity, kWalkSpeed / 2, Sigmoid::kLinear, 0.5};

// The bodies whose orientation is observed, in model order (every body but the world).
constexpr int kObservedBodies = 7;

class WalkerWalk final : public DmcTaskDefinition {
 public:
  std::string name() const override { return kWalkerWalkName; }
  std::string ModelXml() const override { return WithCommonLook("walker", kWalkerBody); }
  double control_timestep() const override { return 0.025; }
  double time_limit() const override { return 25.0; }
  int default_action_repeat() const override { return 2; }
  int state_dim() const override { return 2 * kObservedBodies + 1 + 9; }

  Status Bind(const mjModel& m) override {
    torso_ = mj_name2id(&m, mjOBJ_BODY, "torso");
    const int sensor = mj_name2id(&m, mjOBJ_SENSOR, "torso_subtreelinvel");
    if (torso_ != 1 || sensor < 0 || m.nbody != kObservedBodies + 1 || m.nv != 9 || m.nu != 6) {
      return Fail(ErrorCode::kSimulation,
                  "walker model needs body 1 'torso', 7 bodies, 9 dofs, 6 actuators and the "
                  "sensor 'torso_subtreelinvel'");
    }
    speed_adr_ = m.sensor_adr[sensor];
    return {};
  }

  void InitializeEpisode(const mjModel& m, mjData* d, std::mt19937_64* rng) override {
    // The root pitch is an unlimited hinge (uniform in (-pi, pi)); the root slides stay put.
    RandomiseLimitedAndRotationalJoints(m, d, rng);
  }

  void Observe(const mjModel& m, const mjData& d, double* out) const override {
    // Each body's world xx and xz rotation entries (its pitch as cosine and sine, free of
    // wrap-around), the torso height, then all velocities.
    for (int b = 1; b <= kObservedBodies; ++b) {
      *out++ = d.xmat[9 * b + 0];
      *out++ = d.xmat[9 * b + 2];
    }
    *out++ = d.xpos[3 * torso_ + 2];
    for (int i = 0; i < m.nv; ++i) *out++ = d.qvel[i];
  }

  double Reward(const mjModel& /*m*/, const mjData& d) const override {
    const double standing = Tolerance(d.xpos[3 * torso_ + 2], kStanding);
    const double upright = (1.0 + d.xmat[9 * torso_ + 8]) / 2.0;
    const double stand = (3.0 * standing + upright) / 4.0;
    const double move = Tolerance(d.sensordata[speed_adr_], kMoving);
    return stand * (5.0 * move + 1.0) / 6.0;
  }

 private:
  int torso_ = -1;
  int speed_adr_ = -1;
};

}  // namespace

std::unique_ptr<DmcTaskDefinition> MakeWalkerWalk() { return std::make_unique<WalkerWalk>(); }

}  // namespace eh::suites::dmc
