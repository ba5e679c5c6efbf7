#include "suites/dmc/ball_in_cup.h"

#include <cmath>
#include <random>
#include <string>

#include "suites/dmc/common_look.h"

namespace eh::suites::dmc {
namespace {

// dm_control's loop resamples without bound; a cap keeps a broken model from hanging a worker
// (with this model a contact-free draw takes a handful of tries).
constexpr int kMaxInitAttempts = 1000;

// The ball in cup as MJCF. It follows dm_control's ball_in_cup.xml (google-deepmind/dm_control,
// dm_control/suite/ball_in_cup.xml) in every compiled quantity, names included, as
// tests/suites/dmc/conformance_test.cc checks.
//  - MuJoCo's default options (2 ms steps, gravity on): dm_control's model sets none.
//  - The cup hangs at .6 m on slide joints in x and z with springs (stiffness 20, damping 3)
//    that pull it back to its rest place; gear-5 motors drive them.
//  - The cup is a U of five thin capsules, cup_part_0 to cup_part_4 from the left wall round to
//    the right. Its "target" site, a box of half-sizes .05 in x and z in group 4 (never drawn),
//    is the inside the reward tests; its "cup" site, just under the bottom, anchors the string.
//  - The ball (radius .025) slides in x and z about a point .2 m above the ground, so its qpos
//    is its offset from there; its "ball" site is the string's other end.
//  - The string is a spatial tendon between the two sites, at most .3 m long.
//  - Camera 0 ("cam0") looks at the scene from (0, -1, .8), tilted down.
constexpr const char* kBallInCupBody = R"(
  <default>
    <motor gear="5" ctrllimited="true" ctrlrange="-1 1"/>
    <default class="cup">
      <joint type="slide" damping="3" stiffness="20"/>
      <geom type="capsule" size=".008" material="self"/>
    </default>
  </default>
  <worldbody>
    <light name="light" pos="0 0 2" directional="true" diffuse=".6 .6 .6" specular=".3 .3 .3"/>
    <geom name="ground" type="plane" size=".6 .2 10" material="grid"/>
    <camera name="cam0" pos="0 -1 .8" xyaxes="1 0 0 0 1 2"/>
    <camera name="cam1" pos="0 -1 .4" xyaxes="1 0 0 0 0 1"/>
    <body name="cup" pos="0 0 .6" childclass="cup">
      <joint name="cup_x" axis="1 0 0"/>
      <joint name="cup_z" axis="0 0 1"/>
      <geom name="cup_part_0" fromto="-.05 0 0 -.05 0 -.075"/>
      <geom name="cup_part_1" fromto="-.05 0 -.075 -.025 0 -.1"/>
      <geom name="cup_part_2" fromto="-.025 0 -.1 .025 0 -.1"/>
      <geom name="cup_part_3" fromto=".025 0 -.1 .05 0 -.075"/>
      <geom name="cup_part_4" fromto=".05 0 -.075 .05 0 0"/>
      <site name="cup" pos="0 0 -.108" size=".005"/>
      <site name="target" type="box" pos="0 0 -.05" size=".05 .006 .05" group="4"/>
    </body>
    <body name="ball" pos="0 0 .2">
      <joint name="ball_x" type="slide" axis="1 0 0"/>
      <joint name="ball_z" type="slide" axis="0 0 1"/>
      <geom name="ball" type="sphere" size=".025" material="effector"/>
      <site name="ball" size=".005"/>
    </body>
  </worldbody>
  <actuator>
    <motor name="x" joint="cup_x"/>
    <motor name="z" joint="cup_z"/>
  </actuator>
  <tendon>
    <spatial name="string" limited="true" range="0 .3" width=".003">
      <site site="ball"/>
      <site site="cup"/>
    </spatial>
  </tendon>
)";

class BallInCupCatch final : public DmcTaskDefinition {
 public:
  BallInCupCatch()
      : DmcTaskDefinition({kBallInCupCatchName, /*control_timestep=*/0.02, /*time_limit=*/20.0,
                           /*default_action_repeat=*/4, /*state_dim=*/8}) {}
  std::string ModelXml() const override { return WithCommonLook("ball_in_cup", kBallInCupBody); }

  Status Bind(const mjModel& m) override {
    const int ball_x = mj_name2id(&m, mjOBJ_JOINT, "ball_x");
    const int ball_z = mj_name2id(&m, mjOBJ_JOINT, "ball_z");
    ball_body_ = mj_name2id(&m, mjOBJ_BODY, "ball");
    target_site_ = mj_name2id(&m, mjOBJ_SITE, "target");
    const int ball_geom = mj_name2id(&m, mjOBJ_GEOM, "ball");
    if (ball_x < 0 || ball_z < 0 || ball_body_ < 0 || target_site_ < 0 || ball_geom < 0 ||
        m.nq != 4 || m.nv != 4 || m.nu != 2) {
      return Fail(ErrorCode::kSimulation,
                  "ball_in_cup model needs slides 'ball_x' and 'ball_z', body and geom 'ball', "
                  "site 'target', 4 dofs and 2 actuators");
    }
    ball_x_qpos_ = m.jnt_qposadr[ball_x];
    ball_z_qpos_ = m.jnt_qposadr[ball_z];
    // In the box when the whole ball fits: per axis |offset| < target half-size − ball radius.
    half_x_ = m.site_size[3 * target_site_ + 0] - m.geom_size[3 * ball_geom];
    half_z_ = m.site_size[3 * target_site_ + 2] - m.geom_size[3 * ball_geom];
    return {};
  }

  void InitializeEpisode(mjModel* model, mjData* d, std::mt19937_64* rng) override {
    const mjModel& m = *model;
    // The cup stays at rest at 0; the ball is drawn until it does not touch the cup. The
    // control is still zero after mj_resetData, so actuation plays no part in the check.
    std::uniform_real_distribution<double> x_dist(-0.2, 0.2);
    std::uniform_real_distribution<double> z_dist(0.2, 0.5);
    for (int attempt = 0; attempt < kMaxInitAttempts; ++attempt) {
      d->qpos[ball_x_qpos_] = x_dist(*rng);
      d->qpos[ball_z_qpos_] = z_dist(*rng);
      mj_forward(&m, d);
      if (d->ncon == 0) return;
    }
  }

  void Observe(const mjModel& m, const mjData& d, double* out) const override {
    for (int i = 0; i < m.nq; ++i) out[i] = d.qpos[i];
    for (int i = 0; i < m.nv; ++i) out[m.nq + i] = d.qvel[i];
  }

  double Reward(const mjModel& /*m*/, const mjData& d) const override {
    const double dx = d.site_xpos[3 * target_site_ + 0] - d.xpos[3 * ball_body_ + 0];
    const double dz = d.site_xpos[3 * target_site_ + 2] - d.xpos[3 * ball_body_ + 2];
    return std::abs(dx) < half_x_ && std::abs(dz) < half_z_ ? 1.0 : 0.0;
  }

 private:
  int ball_x_qpos_ = -1;
  int ball_z_qpos_ = -1;
  int ball_body_ = -1;
  int target_site_ = -1;
  double half_x_ = 0.0;
  double half_z_ = 0.0;
};

}  // namespace

std::unique_ptr<DmcTaskDefinition> MakeBallInCupCatch() {
  return std::make_unique<BallInCupCatch>();
}

}  // namespace eh::suites::dmc
