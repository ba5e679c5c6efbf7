#include "suites/dmc/cheetah.h"

#include <random>
#include <string>

#include "suites/dmc/common_look.h"
#include "suites/tolerance.h"

namespace eh::suites::dmc {
namespace {

// The half-cheetah follows dm_control's cheetah.xml (google-deepmind/dm_control,
// dm_control/suite/cheetah.xml) in every compiled quantity, checked by
// tests/suites/dmc/conformance_test.cc: names, masses (settotalmass 14 spread by volume), limb
// capsules, joint ranges, springs and damping, gears, the floor strip, cameras, light and
// statistic. Our notes on why the numbers are what they are:
//  - The root is planar (slide x, slide z, pitch about y) with no spring, damping or armature,
//    so the only forces on the centre of mass are gravity, contacts and the legs.
//  - Each leg hinge carries its own spring and damping (stiffer near the hip); the class values
//    (stiffness 8, damping .01) are only fallbacks, and armature .1 steadies the light links.
//  - The floor is a strip 1.6 m wide from 2 m behind the start to 198 m ahead of it, further
//    than a 10 s episode gets at any speed the cheetah reaches; its third size is the grid
//    spacing the renderer draws.
//  - Camera 0 ("side") looks along +y from 3 m away, tracking the centre of mass; "back" looks
//    from behind and above. The subtree-velocity sensor gives the speed the reward needs.
constexpr const char* kCheetahBody = R"(
  <compiler settotalmass="14"/>
  <statistic extent="2" center="0 0 .7"/>
  <option timestep="0.01"/>
  <default>
    <motor ctrllimited="true" ctrlrange="-1 1"/>
    <default class="limb">
      <joint type="hinge" axis="0 1 0" limited="true" stiffness="8" damping=".01" armature=".1"/>
      <geom type="capsule" size=".046" contype="1" conaffinity="1" condim="3"
            friction=".4 .1 .1" material="self"/>
    </default>
    <default class="root">
      <joint limited="false" stiffness="0" damping="0" armature="0"/>
    </default>
  </default>
  <worldbody>
    <geom name="ground" type="plane" pos="98 0 0" size="100 .8 .5" conaffinity="1"
          material="grid"/>
    <body name="torso" pos="0 0 .7" childclass="limb">
      <light name="light" pos="0 0 2" mode="trackcom"/>
      <camera name="side" pos="0 -3 0" xyaxes="1 0 0 0 0 1" mode="trackcom"/>
      <camera name="back" pos="-1.8 -1.3 .8" xyaxes=".45 -.9 0 .3 .15 .94" mode="trackcom"/>
      <joint name="rootx" class="root" type="slide" axis="1 0 0"/>
      <joint name="rootz" class="root" type="slide" axis="0 0 1"/>
      <joint name="rooty" class="root" type="hinge" axis="0 1 0"/>
      <geom name="torso" fromto="-.5 0 0 .5 0 0"/>
      <geom name="head" pos=".6 0 .1" euler="0 50 0" size=".046 .15"/>
      <!-- Back leg: thigh, shin, foot. Hinges turn about +y, so a positive angle swings a
           hanging link's lower end backwards; ranges are in degrees. -->
      <body name="bthigh" pos="-.5 0 0">
        <joint name="bthigh" range="-30 60" stiffness="240" damping="6"/>
        <geom name="bthigh" pos=".1 0 -.13" euler="0 -218 0" size=".046 .145"/>
        <body name="bshin" pos=".16 0 -.25">
          <joint name="bshin" range="-50 50" stiffness="180" damping="4.5"/>
          <geom name="bshin" pos="-.14 0 -.07" euler="0 -116 0" size=".046 .15"/>
          <body name="bfoot" pos="-.28 0 -.14">
            <joint name="bfoot" range="-230 50" stiffness="120" damping="3"/>
            <geom name="bfoot" pos=".03 0 -.097" euler="0 -15 0" size=".046 .094"/>
          </body>
        </body>
      </body>
      <!-- Front leg, softer springs and smaller gears than the back one. -->
      <body name="fthigh" pos=".5 0 0">
        <joint name="fthigh" range="-57 .4" stiffness="180" damping="4.5"/>
        <geom name="fthigh" pos="-.07 0 -.12" euler="0 30 0" size=".046 .133"/>
        <body name="fshin" pos="-.14 0 -.24">
          <joint name="fshin" range="-70 50" stiffness="120" damping="3"/>
          <geom name="fshin" pos=".065 0 -.09" euler="0 -34 0" size=".046 .106"/>
          <body name="ffoot" pos=".13 0 -.18">
            <joint name="ffoot" range="-28 28" stiffness="60" damping="1.5"/>
            <geom name="ffoot" pos=".045 0 -.07" euler="0 -34 0" size=".046 .07"/>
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
  CheetahRun()
      : DmcTaskDefinition({kCheetahRunName, /*control_timestep=*/0.01, /*time_limit=*/10.0,
                           /*default_action_repeat=*/4, /*state_dim=*/17}) {}
  std::string ModelXml() const override { return WithCommonLook("cheetah", kCheetahBody); }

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

  void InitializeEpisode(mjModel* model, mjData* d, std::mt19937_64* rng) override {
    const mjModel& m = *model;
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
