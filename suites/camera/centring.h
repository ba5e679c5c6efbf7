// Camera centring settings (categories::Centring) as a transform of camera 0 in an environment's
// own model copy.
//
// "Subject" is the centre of mass of the subtree camera 0 is attached to (the whole model for a
// camera on the world body, the tracked body's subtree for tracking cameras), at qpos0, and its
// distance is measured along the camera's view axis. With D that distance and W the half-width
// of the view at the subject (D·tan(fovy/2)·width/height):
//  - centred: camera 0 exactly as the model defines it.
//  - off-centre: the camera moves back along its view axis to 1.25·D (the robot's linear size
//    ×0.8, area ×0.64) and sideways along its own +x axis by 0.46·(1.25·W), so the subject sits at
//    27 % of the frame width from the left edge (centred: 50 %).
//  - zoomed-out: the camera moves back to 2·D (linear size ×0.5, area ×0.25), subject centred,
//    so even a centre crop keeps much background.
// Orientation and fovy are unchanged. The offset is written into cam_pos (in the parent body's
// frame), cam_pos0 and cam_poscom0 (world-frame offsets used by track/trackcom cameras), so fixed
// and tracking cameras both keep working.
#pragma once

#include <mujoco/mujoco.h>

#include "categories/properties.h"
#include "common/status.h"

namespace eh::suites::camera {

/// The numbers behind one centring setting.
struct CentringParams {
  double distance_scale = 1.0;      ///< new subject distance / original
  double subject_x_fraction = 0.5;  ///< subject's horizontal position, fraction of width from left
};

/// The documented parameters of `centring` (see the header comment).
CentringParams CentringParameters(categories::Centring centring);

/// Moves camera 0 of `model` for `centring` at a width×height render; a no-op for centred.
/// kInvalidArgument if the model has no camera; kUnavailable for cameras that re-aim at a target
/// body (targetbody modes), where a position offset would not shift the subject in the frame.
Status ApplyCentring(categories::Centring centring, int width, int height, mjModel* model);

}  // namespace eh::suites::camera
