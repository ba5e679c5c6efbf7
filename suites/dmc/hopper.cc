#include "suites/dmc/hopper.h"

#include <cmath>
#include <random>
#include <string>

#include "suites/dmc/common_look.h"
#include "suites/dmc/randomise.h"
#include "suites/tolerance.h"

namespace eh::suites::dmc {
namespace {

// The planar hopper follows dm_control's hopper.xml (google-deepmind/dm_control,
// dm_control/suite/hopper.xml) in every compiled quantity, checked by
// tests/suites/dmc/conformance_test.cc: names, capsule limbs, joint ranges, gears, touch sites, the
// floor strip, cameras, light and statistic. Our notes on the numbers:
//  - The root is planar (slide x, slide z, pitch about y; no spring, damping or armature), so
//    qpos[0] is the distance hopped, which the observation leaves out.
//  - Waist, hip, knee and ankle hinges turn about +y with damping .05 and armature .2 (rotor
//    inertia added to each hinge, large beside the light links).
//  - The touch sites are 5 cm spheres at the toe and heel ends of the foot; each touch sensor
//    sums the normal force of the contacts inside its sphere. Group 3 keeps them undrawn.
//  - Both cameras are in the world but track the centre of mass: "cam0" (camera 0) from 2.8 m
//    to the side, "back" from behind. The floor is a strip 2 m wide from 2 m behind the start
//    to 98 m ahead; its friction is MuJoCo's default.
constexpr const char* kHopperBody = R"(
  <option timestep="0.005"/>
  <statistic extent="2" center="0 0 .5"/>
  <default>
    <motor ctrllimited="true" ctrlrange="-1 1"/>
    <default class="hopper">
      <joint type="hinge" axis="0 1 0" limited="true" damping=".05" armature=".2"/>
      <geom type="capsule" material="self"/>
      <site type="sphere" size=".05" group="3"/>
    </default>
    <default class="root">
      <joint limited="false" stiffness="0" damping="0" armature="0"/>
    </default>
  </default>
  <worldbody>
    <camera name="cam0" pos="0 -2.8 .8" xyaxes="1 0 0 0 0 1" mode="trackcom"/>
    <camera name="back" pos="-2 -.2 1.2" xyaxes=".2 -1 0 .5 0 2" mode="trackcom"/>
    <geom name="floor" type="plane" pos="48 0 0" size="50 1 .2" conaffinity="1" material="grid"/>
    <body name="torso" pos="0 0 1" childclass="hopper">
      <light name="top" pos="0 0 2" mode="trackcom"/>
      <joint name="rootx" class="root" type="slide" axis="1 0 0"/>
      <joint name="rootz" class="root" type="slide" axis="0 0 1"/>
      <joint name="rooty" class="root" type="hinge" axis="0 1 0"/>
      <geom name="torso" fromto="0 0 -.05 0 0 .2" size=".0653"/>
      <geom name="nose" fromto=".08 0 .13 .15 0 .14" size=".03"/>
      <body name="pelvis" pos="0 0 -.05">
        <joint name="waist" range="-30 30"/>
        <geom name="pelvis" fromto="0 0 0 0 0 -.15" size=".065"/>
        <body name="thigh" pos="0 0 -.2">
          <joint name="hip" range="-170 10"/>
          <geom name="thigh" fromto="0 0 0 0 0 -.33" size=".04"/>
          <body name="calf" pos="0 0 -.33">
            <joint name="knee" range="5 150"/>
            <geom name="calf" fromto="0 0 0 0 0 -.32" size=".03"/>
            <body name="foot" pos="0 0 -.32">
              <joint name="ankle" range="-45 45"/>
              <geom name="foot" fromto="-.08 0 0 .17 0 0" size=".04"/>
              <site name="touch_toe" pos=".17 0 0"/>
              <site name="touch_heel" pos="-.08 0 0"/>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <sensor>
    <subtreelinvel name="torso_subtreelinvel" body="torso"/>
    <touch name="touch_toe" site="touch_toe"/>
    <touch name="touch_heel" site="touch_heel"/>
  </sensor>
  <actuator>
    <motor name="waist" joint="waist" gear="30"/>
    <motor name="hip" joint="hip" gear="40"/>
    <motor name="knee" joint="knee" gear="30"/>
    <motor name="ankle" joint="ankle" gear="10"/>
  </actuator>
)";

// Torso-above-foot heights counted as standing (dm_control's _STAND_HEIGHT up to 2, with no
// margin, so standing is 0 or 1) and the hopping speed (_HOP_SPEED, margin half of it).
constexpr double kStandHeight = 0.6;
constexpr double kHopSpeed = 2.0;
constexpr ToleranceParams kStanding{kStandHeight, 2.0, 0.0, Sigmoid::kGaussian, 0.1};
// Linear with value .5 at one margin: equals clip(v / 2, 0, 1).
constexpr ToleranceParams kHopping{kHopSpeed, kInfinity, kHopSpeed / 2, Sigmoid::kLinear, 0.5};

class HopperHop final : public DmcTaskDefinition {
 public:
  HopperHop()
      : DmcTaskDefinition({kHopperHopName, /*control_timestep=*/0.02, /*time_limit=*/20.0,
                           /*default_action_repeat=*/4, /*state_dim=*/15}) {}
  std::string ModelXml() const override { return WithCommonLook("hopper", kHopperBody); }

  Status Bind(const mjModel& m) override {
    torso_ = mj_name2id(&m, mjOBJ_BODY, "torso");
    foot_ = mj_name2id(&m, mjOBJ_BODY, "foot");
    const int speed = mj_name2id(&m, mjOBJ_SENSOR, "torso_subtreelinvel");
    const int toe = mj_name2id(&m, mjOBJ_SENSOR, "touch_toe");
    const int heel = mj_name2id(&m, mjOBJ_SENSOR, "touch_heel");
    if (torso_ < 0 || foot_ < 0 || speed < 0 || toe < 0 || heel < 0 || m.nq != 7 || m.nv != 7 ||
        m.nu != 4) {
      return Fail(ErrorCode::kSimulation,
                  "hopper model needs bodies 'torso' and 'foot', 7 dofs, 4 actuators and the "
                  "sensors 'torso_subtreelinvel', 'touch_toe' and 'touch_heel'");
    }
    speed_adr_ = m.sensor_adr[speed];
    toe_adr_ = m.sensor_adr[toe];
    heel_adr_ = m.sensor_adr[heel];
    return {};
  }

  void InitializeEpisode(mjModel* model, mjData* d, std::mt19937_64* rng) override {
    const mjModel& m = *model;
    // The root pitch is an unlimited hinge (uniform in (-pi, pi)); the root slides stay put.
    RandomiseLimitedAndRotationalJoints(m, d, rng);
  }

  void Observe(const mjModel& m, const mjData& d, double* out) const override {
    // Positions without the root x, all velocities, then the touch forces compressed by
    // log(1 + f) since impacts span orders of magnitude.
    for (int i = 1; i < m.nq; ++i) *out++ = d.qpos[i];
    for (int i = 0; i < m.nv; ++i) *out++ = d.qvel[i];
    *out++ = std::log1p(d.sensordata[toe_adr_]);
    *out++ = std::log1p(d.sensordata[heel_adr_]);
  }

  double Reward(const mjModel& /*m*/, const mjData& d) const override {
    // Height of the torso's centre of mass above the foot's, so a hop counts while airborne.
    const double height = d.xipos[3 * torso_ + 2] - d.xipos[3 * foot_ + 2];
    const double standing = Tolerance(height, kStanding);
    const double hopping = Tolerance(d.sensordata[speed_adr_], kHopping);
    return standing * hopping;
  }

 private:
  int torso_ = -1;
  int foot_ = -1;
  int speed_adr_ = -1;
  int toe_adr_ = -1;
  int heel_adr_ = -1;
};

}  // namespace

std::unique_ptr<DmcTaskDefinition> MakeHopperHop() { return std::make_unique<HopperHop>(); }

}  // namespace eh::suites::dmc
