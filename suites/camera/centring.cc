#include "suites/camera/centring.h"

#include <cmath>

#include "suites/mujoco/model.h"

namespace eh::suites::camera {
namespace {

constexpr double kPi = 3.14159265358979323846;

}  // namespace

CentringParams CentringParameters(categories::Centring centring) {
  switch (centring) {
    case categories::Centring::kCentred:
      return {1.0, 0.5};
    case categories::Centring::kOffCentre:
      return {1.25, 0.27};
    case categories::Centring::kZoomedOut:
      return {2.0, 0.5};
  }
  return {};
}

Status ApplyCentring(categories::Centring centring, int width, int height, mjModel* model) {
  if (centring == categories::Centring::kCentred) return {};
  if (model->ncam < 1) {
    return Fail(ErrorCode::kInvalidArgument, "model has no camera to apply centring to");
  }
  const int mode = model->cam_mode[0];
  if (mode == mjCAMLIGHT_TARGETBODY || mode == mjCAMLIGHT_TARGETBODYCOM) {
    return Fail(ErrorCode::kUnavailable,
                "centring '" + categories::ToString(centring) +
                    "' needs camera 0 to be fixed or tracking; it re-aims at a target body");
  }
  auto data = mujoco::MakeData(*model);
  EH_TRY(data);
  mjData* d = data->get();
  // The reference pose: qpos0, where the compiler computed cam_pos0 and cam_poscom0.
  mj_forward(model, d);

  const mjtNum* campos = d->cam_xpos;  // camera 0
  const mjtNum* cammat = d->cam_xmat;  // columns: camera x (right), y (up), z (backwards)
  const int body = model->cam_bodyid[0];
  const mjtNum* subject = d->subtree_com + 3 * body;
  const mjtNum right[3] = {cammat[0], cammat[3], cammat[6]};
  const mjtNum back[3] = {cammat[2], cammat[5], cammat[8]};
  double distance = 0.0;
  for (int i = 0; i < 3; ++i) distance -= (subject[i] - campos[i]) * back[i];
  if (!(distance > 0.0)) {
    return Fail(ErrorCode::kUnavailable, "centring '" + categories::ToString(centring) +
                                             "': camera 0 does not look at its subject");
  }

  const CentringParams p = CentringParameters(centring);
  const double new_distance = p.distance_scale * distance;
  const double half_width = new_distance * std::tan(0.5 * model->cam_fovy[0] * kPi / 180.0) *
                            static_cast<double>(width) / static_cast<double>(height);
  // Moving the camera right by s puts the subject s/half_width half-widths left of the centre.
  const double lateral = (0.5 - p.subject_x_fraction) * 2.0 * half_width;
  mjtNum offset[3];
  for (int i = 0; i < 3; ++i) {
    offset[i] = lateral * right[i] + (new_distance - distance) * back[i];
  }
  // cam_pos is in the parent body's frame; the tracking offsets are world-frame vectors.
  mjtNum local[3];
  mju_rotVecMatT(local, offset, d->xmat + 9 * body);
  for (int i = 0; i < 3; ++i) {
    model->cam_pos[i] += local[i];
    model->cam_pos0[i] += offset[i];
    model->cam_poscom0[i] += offset[i];
  }
  return {};
}

}  // namespace eh::suites::camera
