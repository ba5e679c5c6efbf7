#include "suites/dmc/cartpole.h"

#include <cmath>
#include <random>
#include <string>

#include "suites/dmc/common_look.h"
#include "suites/tolerance.h"

namespace eh::suites::dmc {
namespace {

constexpr double kPi = 3.14159265358979323846;

// This project's model of the cart-pole, from the published task facts: contacts off, RK4 at
// 10 ms, a 1 kg cart on a ±1.8 m rail driven by a gear-10 motor, a 0.1 kg, 1 m capsule pole on a
// hinge about y (angle 0 = upright). Camera 0 looks along +y at the rail from 4 m away.
constexpr const char* kCartpoleBody = R"(
  <option timestep="0.01" integrator="RK4">
    <flag contact="disable"/>
  </option>
  <worldbody>
    <light name="top" pos="0 0 6" dir="0 0 -1"/>
    <camera name="fixed" pos="0 -4 1" zaxis="0 -1 0"/>
    <geom name="floor" type="plane" pos="0 0 -.05" size="4 4 .2" material="grid"/>
    <geom name="rail_front" type="capsule" fromto="-2 -.07 1 2 -.07 1" size=".02"
          material="decoration"/>
    <geom name="rail_back" type="capsule" fromto="-2 .07 1 2 .07 1" size=".02"
          material="decoration"/>
    <body name="cart" pos="0 0 1">
      <joint name="slider" type="slide" axis="1 0 0" limited="true" range="-1.8 1.8"
             damping="5e-4"/>
      <geom name="cart" type="box" size=".2 .15 .1" mass="1" material="self"/>
      <body name="pole">
        <joint name="hinge" type="hinge" axis="0 1 0" damping="2e-6"/>
        <geom name="pole" type="capsule" fromto="0 0 0 0 0 1" size=".045" mass=".1"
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
  std::string name() const override { return kCartpoleSwingupName; }
  std::string ModelXml() const override { return WithCommonLook("cartpole", kCartpoleBody); }
  double control_timestep() const override { return 0.01; }
  double time_limit() const override { return 10.0; }
  int default_action_repeat() const override { return 8; }
  int state_dim() const override { return 5; }

  Status Bind(const mjModel& m) override {
    const int slider = mj_name2id(&m, mjOBJ_JOINT, "slider");
    const int hinge = mj_name2id(&m, mjOBJ_JOINT, "hinge");
    pole_body_ = mj_name2id(&m, mjOBJ_BODY, "pole");
    if (slider < 0 || hinge < 0 || pole_body_ < 0 || m.nu != 1) {
      return Fail(ErrorCode::kSimulation,
                  "cartpole model needs joints 'slider' and 'hinge', body 'pole' and 1 actuator");
    }
    slider_qpos_ = m.jnt_qposadr[slider];
    slider_dof_ = m.jnt_dofadr[slider];
    hinge_qpos_ = m.jnt_qposadr[hinge];
    hinge_dof_ = m.jnt_dofadr[hinge];
    return {};
  }

  void InitializeEpisode(const mjModel& m, mjData* d, std::mt19937_64* rng) override {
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
