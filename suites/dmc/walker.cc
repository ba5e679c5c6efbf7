#include "suites/dmc/walker.h"

#include <random>
#include <string>

#include "suites/dmc/common_look.h"
#include "suites/dmc/randomise.h"
#include "suites/tolerance.h"

namespace eh::suites::dmc {
namespace {

// The planar walker follows dm_control's walker.xml (google-deepmind/dm_control,
// dm_control/suite/walker.xml) in every compiled quantity, checked by
// tests/suites/dmc/conformance_test.cc: names, capsule limbs, joint ranges and limit softness,
// gears, the floor strip, cameras, light and statistic. Our notes on the numbers:
//  - The root is planar (slide z, slide x, pitch about y; no damping or armature), in that
//    order, so qpos[0] is the height offset and qpos[1] the distance walked.
//  - The leg hinges turn about -y, so a positive hip angle swings the thigh forward (+x) and
//    the knee's -150..0 range bends it backwards, as a knee does.
//  - Every joint has damping .1 and armature .01, and limit impedance (solimplimit) rising
//    from 0 to .99 over the first .01 of violation.
//  - The robot's geoms collide with the floor only (conaffinity 0), the legs not with each
//    other; the floor is a strip 1.6 m wide from 2 m behind the start to 498 m ahead.
//  - Each shin body's origin is the middle of the shin, with the knee .25 m above it, and each
//    foot's capsule lies along x from 4 cm behind the ankle to 16 cm ahead of it, so at the
//    initial pose (torso at 1.3 m) the soles just touch the floor.
//  - Camera 0 ("side") follows the centre of mass from 2 m to the side, tilted down 30 deg;
//    "back" looks from behind. The subtree-velocity sensor gives the walking speed.
constexpr const char* kWalkerBody = R"(
  <option timestep="0.0025"/>
  <statistic extent="2" center="0 0 1"/>
  <default>
    <joint limited="true" damping=".1" armature=".01" solimplimit="0 .99 .01"/>
    <geom contype="1" conaffinity="0" friction=".7 .1 .1"/>
    <site size=".01"/>
    <motor ctrllimited="true" ctrlrange="-1 1"/>
    <default class="walker">
      <joint axis="0 -1 0"/>
      <geom type="capsule" material="self"/>
    </default>
  </default>
  <worldbody>
    <geom name="floor" type="plane" pos="248 0 0" size="250 .8 .2" conaffinity="1"
          material="grid"/>
    <body name="torso" pos="0 0 1.3" childclass="walker">
      <light name="light" pos="0 0 2" mode="trackcom"/>
      <camera name="side" pos="0 -2 .7" euler="60 0 0" mode="trackcom"/>
      <camera name="back" pos="-2 0 .5" xyaxes="0 -1 0 1 0 3" mode="trackcom"/>
      <joint name="rootz" type="slide" axis="0 0 1" limited="false" damping="0" armature="0"/>
      <joint name="rootx" type="slide" axis="1 0 0" limited="false" damping="0" armature="0"/>
      <joint name="rooty" type="hinge" axis="0 1 0" limited="false" damping="0" armature="0"/>
      <geom name="torso" size=".07 .3"/>
      <body name="right_thigh" pos="0 -.05 -.3">
        <joint name="right_hip" range="-20 100"/>
        <geom name="right_thigh" pos="0 0 -.225" size=".05 .225"/>
        <body name="right_leg" pos="0 0 -.7">
          <joint name="right_knee" pos="0 0 .25" range="-150 0"/>
          <geom name="right_leg" size=".04 .25"/>
          <body name="right_foot" pos=".06 0 -.25">
            <joint name="right_ankle" pos="-.06 0 0" range="-45 45"/>
            <geom name="right_foot" zaxis="1 0 0" size=".05 .1"/>
          </body>
        </body>
      </body>
      <body name="left_thigh" pos="0 .05 -.3">
        <joint name="left_hip" range="-20 100"/>
        <geom name="left_thigh" pos="0 0 -.225" size=".05 .225"/>
        <body name="left_leg" pos="0 0 -.7">
          <joint name="left_knee" pos="0 0 .25" range="-150 0"/>
          <geom name="left_leg" size=".04 .25"/>
          <body name="left_foot" pos=".06 0 -.25">
            <joint name="left_ankle" pos="-.06 0 0" range="-45 45"/>
            <geom name="left_foot" zaxis="1 0 0" size=".05 .1"/>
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
  WalkerWalk()
      : DmcTaskDefinition({kWalkerWalkName, /*control_timestep=*/0.025, /*time_limit=*/25.0,
                           /*default_action_repeat=*/2,
                           /*state_dim=*/2 * kObservedBodies + 1 + 9}) {}
  std::string ModelXml() const override { return WithCommonLook("walker", kWalkerBody); }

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

  void InitializeEpisode(mjModel* model, mjData* d, std::mt19937_64* rng) override {
    const mjModel& m = *model;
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
