#include "suites/dmc/cartpole.h"

#include <cmath>
#include <random>
#include <string>

#include "suites/dmc/common_look.h"
#include "suites/tolerance.h"

namespace eh::suites::dmc {
namespace {

constexpr double kPi = 3.14159265358979323846;

// The cart-pole as MJCF. It follows dm_control's cartpole.xml (google-deepmind/dm_control,
// dm_control/suite/cartpole.xml) in every compiled quantity, names included, as
// tests/suites/dmc/conformance_test.cc checks.
//  - RK4 at 10 ms with contacts off (nothing touches anything); the energy flag is on because
//    dm_control's model turns it on, which puts it in the compiled options.
//  - The slider's end stops are softer than MuJoCo's default (solreflimit time constant .08 s
//    instead of .02), as dm_control sets them; they act only when the cart reaches ±1.8 m.
//  - dm_control writes the pole through a "pole" default class so that its multi-pole variants
//    can stack copies; with a single pole the attributes are simply written on it.
//  - Camera 0 ("fixed") is the one dm_control's pixel benchmarks render (camera_id=0); the
//    second follows the cart.
constexpr const char* kCartpoleBody = R"(
  <option timestep="0.01" integrator="RK4">
    <flag contact="disable" energy="enable"/>
  </option>
  <worldbody>
    <light name="light" pos="0 0 6"/>
    <camera name="fixed" pos="0 -4 1" zaxis="0 -1 0"/>
    <camera name="lookatcart" mode="targetbody" target="cart" pos="0 -2 2"/>
    <geom name="floor" type="plane" pos="0 0 -.05" size="4 4 .2" material="grid"/>
    <!-- Two decorative rails, 4 m long, either side of the cart's path. -->
    <geom name="rail1" type="capsule" fromto="-2 .07 1 2 .07 1" size=".02"
          material="decoration"/>
    <geom name="rail2" type="capsule" fromto="-2 -.07 1 2 -.07 1" size=".02"
          material="decoration"/>
    <body name="cart" pos="0 0 1">
      <joint name="slider" type="slide" axis="1 0 0" limited="true" range="-1.8 1.8"
             solreflimit=".08 1" damping="5e-4"/>
      <geom name="cart" type="box" size=".2 .15 .1" mass="1" material="self"/>
      <!-- Angle 0 is upright: the pole's capsule runs 1 m up from the hinge. -->
      <body name="pole_1">
        <joint name="hinge_1" type="hinge" axis="0 1 0" damping="2e-6"/>
        <geom name="pole_1" type="capsule" fromto="0 0 0 0 0 1" size=".045" mass=".1"
              material="self"/>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor name="slide" joint="slider" gear="10" ctrllimited="true" ctrlrange="-1 1"/>
  </actuator>
)";

// Reward terms, as dm_control's cartpole defines them (bounds (0, 0), i.e. "at zero").
constexpr ToleranceParams kCentered{0.0, 0.0, 2.0, Sigmoid::kGaussian, 0.1};
constexpr ToleranceParams kSmallControl{0.0, 0.0, 1.0, Sigmoid::kQuadratic, 0.0};
constexpr ToleranceParams kSmallVelocity{0.0, 0.0, 5.0, Sigmoid::kGaussian, 0.1};

class CartpoleSwingup final : public DmcTaskDefinition {
 public:
  CartpoleSwingup()
      : DmcTaskDefinition({kCartpoleSwingupName, /*control_timestep=*/0.01, /*time_limit=*/10.0,
                           /*default_action_repeat=*/8, /*state_dim=*/5}) {}
  std::string ModelXml() const override { return WithCommonLook("cartpole", kCartpoleBody); }

  Status Bind(const mjModel& m) override {
    const int slider = mj_name2id(&m, mjOBJ_JOINT, "slider");
    const int hinge = mj_name2id(&m, mjOBJ_JOINT, "hinge_1");
    pole_body_ = mj_name2id(&m, mjOBJ_BODY, "pole_1");
    if (slider < 0 || hinge < 0 || pole_body_ < 0 || m.nu != 1) {
      return Fail(
          ErrorCode::kSimulation,
          "cartpole model needs joints 'slider' and 'hinge_1', body 'pole_1' and 1 actuator");
    }
    slider_qpos_ = m.jnt_qposadr[slider];
    slider_dof_ = m.jnt_dofadr[slider];
    hinge_qpos_ = m.jnt_qposadr[hinge];
    hinge_dof_ = m.jnt_dofadr[hinge];
    return {};
  }

  void InitializeEpisode(mjModel* model, mjData* d, std::mt19937_64* rng) override {
    const mjModel& m = *model;
    // Swing-up: the pole starts hanging down; small noise on both positions and velocities.
    std::normal_distribution<double> normal(0.0, 1.0);
    d->qpos[slider_qpos_] = 0.01 * normal(*rng);
    d->qpos[hinge_qpos_] = kPi + 0.01 * normal(*rng);
    for (int i = 0; i < m.nv; ++i) d->qvel[i] = 0.01 * normal(*rng);
  }

  void Observe(const mjModel& /*m*/, const mjData& d, double* out) const override {
    // Cart position, then the pole's world zz and xz rotation entries (cos and sin of its
    // angle, which avoids the angle's wrap-around), then the two velocities.
    const mjtNum* xmat = d.xmat + 9 * pole_body_;
    out[0] = d.qpos[slider_qpos_];
    out[1] = xmat[8];
    out[2] = xmat[2];
    out[3] = d.qvel[slider_dof_];
    out[4] = d.qvel[hinge_dof_];
  }

  double Reward(const mjModel& /*m*/, const mjData& d) const override {
    const double cosine = d.xmat[9 * pole_body_ + 8];
    const double upright = (cosine + 1.0) / 2.0;
    const double centered = (1.0 + Tolerance(d.qpos[slider_qpos_], kCentered)) / 2.0;
    const double small_control = (4.0 + Tolerance(d.ctrl[0], kSmallControl)) / 5.0;
    const double small_velocity = (1.0 + Tolerance(d.qvel[hinge_dof_], kSmallVelocity)) / 2.0;
    return upright * centered * small_control * small_velocity;
  }

 private:
  int slider_qpos_ = -1;
  int slider_dof_ = -1;
  int hinge_qpos_ = -1;
  int hinge_dof_ = -1;
  int pole_body_ = -1;
};

}  // namespace

std::unique_ptr<DmcTaskDefinition> MakeCartpoleSwingup() {
  return std::make_unique<CartpoleSwingup>();
}

}  // namespace eh::suites::dmc
