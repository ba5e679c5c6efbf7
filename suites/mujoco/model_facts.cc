#include "suites/mujoco/model_facts.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <map>

#include "common/enum_names.h"
#include "suites/mujoco/model.h"

namespace eh::suites::mujoco {
namespace {

using nlohmann::json;

json Vec(const mjtNum* v, int n) {
  json a = json::array();
  for (int i = 0; i < n; ++i) a.push_back(static_cast<double>(v[i]));
  return a;
}

json Vecf(const float* v, int n) {
  json a = json::array();
  for (int i = 0; i < n; ++i) a.push_back(static_cast<double>(v[i]));
  return a;
}

std::string Name(const mjModel& m, mjtObj type, int id) {
  const char* n = mj_id2name(&m, type, id);
  return n ? n : "";
}

// A stable key for element `id` of a kind whose owner body is `body`: its name, or
// "<body name>#<k>" for the k-th unnamed one of that kind on the body.
class Keys {
 public:
  Keys(const mjModel& m, mjtObj type) : m_(m), type_(type) {}
  std::string operator()(int id, int body) {
    std::string n = Name(m_, type_, id);
    if (!n.empty()) return n;
    const std::string b = body >= 0 ? Name(m_, mjOBJ_BODY, body) : "world";
    return fmt::format("{}#{}", b.empty() ? fmt::format("body{}", body) : b, counts_[body]++);
  }

 private:
  const mjModel& m_;
  mjtObj type_;
  std::map<int, int> counts_;
};

// A world axis (column `c` of a row-major 3x3 matrix) with its sign fixed so the first
// component of magnitude above 1e-9 is positive: capsules, cylinders and boxes are symmetric
// under flipping an axis, so two models that build the same geom from opposite ends agree.
json Axis(const mjtNum* xmat, int c) {
  mjtNum v[3] = {xmat[c], xmat[3 + c], xmat[6 + c]};
  for (double x : v) {
    if (std::abs(x) > 1e-9) {
      if (x < 0) {
        for (auto& y : v) y = -y;
      }
      break;
    }
  }
  return Vec(v, 3);
}

// The names the facts use for MuJoCo's geom, joint and camera-mode enums ("other" for values
// the control suite never uses).
constexpr auto kGeomTypeNames = MakeEnumNames<mjtGeom>("geom type",
                                                       {{mjGEOM_PLANE, "plane"},
                                                        {mjGEOM_HFIELD, "hfield"},
                                                        {mjGEOM_SPHERE, "sphere"},
                                                        {mjGEOM_CAPSULE, "capsule"},
                                                        {mjGEOM_ELLIPSOID, "ellipsoid"},
                                                        {mjGEOM_CYLINDER, "cylinder"},
                                                        {mjGEOM_BOX, "box"},
                                                        {mjGEOM_MESH, "mesh"}},
                                                       "other");
constexpr auto kJointTypeNames = MakeEnumNames<mjtJoint>(
    "joint type",
    {{mjJNT_FREE, "free"}, {mjJNT_BALL, "ball"}, {mjJNT_SLIDE, "slide"}, {mjJNT_HINGE, "hinge"}},
    "other");
constexpr auto kCameraModeNames =
    MakeEnumNames<mjtCamLight>("camera mode",
                               {{mjCAMLIGHT_FIXED, "fixed"},
                                {mjCAMLIGHT_TRACK, "track"},
                                {mjCAMLIGHT_TRACKCOM, "trackcom"},
                                {mjCAMLIGHT_TARGETBODY, "targetbody"},
                                {mjCAMLIGHT_TARGETBODYCOM, "targetbodycom"}},
                               "other");

const char* GeomTypeName(int t) { return kGeomTypeNames.ToString(static_cast<mjtGeom>(t)); }
const char* JointTypeName(int t) { return kJointTypeNames.ToString(static_cast<mjtJoint>(t)); }
const char* CameraModeName(int t) { return kCameraModeNames.ToString(static_cast<mjtCamLight>(t)); }

// The number of meaningful geom size entries for a geom type (the rest are padding).
int SizeCount(int type) {
  switch (type) {
    case mjGEOM_SPHERE:
      return 1;
    case mjGEOM_CAPSULE:
    case mjGEOM_CYLINDER:
      return 2;
    default:
      return 3;
  }
}

// The colour a geom is drawn with: its material's when it has one and its own rgba is MuJoCo's
// default (the renderer's rule), else its own.
json DrawnRgba(const mjModel& m, int g) {
  const float* own = m.geom_rgba + 4 * g;
  const bool is_default = own[0] == 0.5f && own[1] == 0.5f && own[2] == 0.5f && own[3] == 1.0f;
  const int mat = m.geom_matid[g];
  if (mat >= 0 && is_default) return Vecf(m.mat_rgba + 4 * mat, 4);
  return Vecf(own, 4);
}

// A fixed-control rollout from qpos0: every actuator driven by a slow sine across its control
// range (phase-shifted per actuator), qpos and qvel recorded after 100 and 400 physics steps. Two
// models that agree here agree in their dynamics, contacts included, not only in their numbers.
json Rollout(const mjModel& m) {
  auto data = MakeData(m);
  if (!data) return {{"error", data.error().message}};
  mjData* d = data->get();
  json out = json::object();
  for (int step = 1; step <= 400; ++step) {
    for (int a = 0; a < m.nu; ++a) {
      const mjtNum lo = m.actuator_ctrllimited[a] ? m.actuator_ctrlrange[2 * a] : -1.0;
      const mjtNum hi = m.actuator_ctrllimited[a] ? m.actuator_ctrlrange[2 * a + 1] : 1.0;
      d->ctrl[a] = 0.5 * (lo + hi) + 0.5 * (hi - lo) * std::sin(0.02 * step + a);
    }
    mj_step(&m, d);
    if (step == 100 || step == 400) {
      out[std::to_string(step)] = {{"qpos", Vec(d->qpos, m.nq)}, {"qvel", Vec(d->qvel, m.nv)}};
    }
  }
  return out;
}

// The facts of every body but the world: parent, mass, inertia and centre of mass.
json BodyFacts(const mjModel& m, const mjData* d) {
  json bodies = json::object();
  Keys body_keys(m, mjOBJ_BODY);
  for (int b = 1; b < m.nbody; ++b) {
    bodies[body_keys(b, m.body_parentid[b])] = {
        {"parent",
         b > 0 && m.body_parentid[b] > 0 ? Name(m, mjOBJ_BODY, m.body_parentid[b]) : "world"},
        {"mass", m.body_mass[b]},
        {"inertia", Vec(m.body_inertia + 3 * b, 3)},
        {"com", Vec(d->xipos + 3 * b, 3)}};
  }
  return bodies;
}

// The facts of every joint: type, frame at the initial pose, range and limit softness, dynamics.
json JointFacts(const mjModel& m, const mjData* d) {
  json joints = json::object();
  Keys joint_keys(m, mjOBJ_JOINT);
  for (int j = 0; j < m.njnt; ++j) {
    const int dof = m.jnt_dofadr[j];
    joints[joint_keys(j, m.jnt_bodyid[j])] = {
        {"type", JointTypeName(m.jnt_type[j])},
        {"body", Name(m, mjOBJ_BODY, m.jnt_bodyid[j])},
        {"anchor", Vec(d->xanchor + 3 * j, 3)},
        {"axis", Vec(d->xaxis + 3 * j, 3)},
        {"limited", m.jnt_limited[j]},
        {"range", m.jnt_limited[j] ? Vec(m.jnt_range + 2 * j, 2) : json::array()},
        {"solreflimit", Vec(m.jnt_solref + mjNREF * j, mjNREF)},
        {"solimplimit", Vec(m.jnt_solimp + mjNIMP * j, mjNIMP)},
        {"stiffness", m.jnt_stiffness[j]},
        {"springref", m.qpos_spring[m.jnt_qposadr[j]]},
        {"damping", m.dof_damping[dof]},
        {"armature", m.dof_armature[dof]},
        {"frictionloss", m.dof_frictionloss[dof]},
        {"margin", m.jnt_margin[j]}};
  }
  return joints;
}

// The facts of every geom: type, size, pose, contact settings, material and drawn colour.
json GeomFacts(const mjModel& m, const mjData* d) {
  json geoms = json::object();
  Keys geom_keys(m, mjOBJ_GEOM);
  for (int g = 0; g < m.ngeom; ++g) {
    const int type = m.geom_type[g];
    json geom = {{"type", GeomTypeName(type)},
                 {"body", m.geom_bodyid[g] > 0 ? Name(m, mjOBJ_BODY, m.geom_bodyid[g]) : "world"},
                 {"size", Vec(m.geom_size + 3 * g, SizeCount(type))},
                 {"pos", Vec(d->geom_xpos + 3 * g, 3)},
                 {"contype", m.geom_contype[g]},
                 {"conaffinity", m.geom_conaffinity[g]},
                 {"condim", m.geom_condim[g]},
                 {"group", m.geom_group[g]},
                 {"friction", Vec(m.geom_friction + 3 * g, 3)},
                 {"solref", Vec(m.geom_solref + mjNREF * g, mjNREF)},
                 {"solimp", Vec(m.geom_solimp + mjNIMP * g, mjNIMP)},
                 {"margin", m.geom_margin[g]},
                 {"material", m.geom_matid[g] >= 0 ? Name(m, mjOBJ_MATERIAL, m.geom_matid[g]) : ""},
                 {"rgba", DrawnRgba(m, g)}};
    if (type != mjGEOM_SPHERE) geom["zaxis"] = Axis(d->geom_xmat + 9 * g, 2);
    if (type == mjGEOM_BOX || type == mjGEOM_ELLIPSOID) {
      geom["xaxis"] = Axis(d->geom_xmat + 9 * g, 0);
    }
    geoms[geom_keys(g, m.geom_bodyid[g])] = std::move(geom);
  }
  return geoms;
}

// The facts of every site: body, type, size, position, material.
json SiteFacts(const mjModel& m, const mjData* d) {
  json sites = json::object();
  Keys site_keys(m, mjOBJ_SITE);
  for (int s = 0; s < m.nsite; ++s) {
    sites[site_keys(s, m.site_bodyid[s])] = {
        {"body", m.site_bodyid[s] > 0 ? Name(m, mjOBJ_BODY, m.site_bodyid[s]) : "world"},
        {"type", GeomTypeName(m.site_type[s])},
        {"size", Vec(m.site_size + 3 * s, SizeCount(m.site_type[s]))},
        {"pos", Vec(d->site_xpos + 3 * s, 3)},
        {"material", m.site_matid[s] >= 0 ? Name(m, mjOBJ_MATERIAL, m.site_matid[s]) : ""}};
  }
  return sites;
}

// The facts of every camera: body, mode and pose at the initial state, field of view.
json CameraFacts(const mjModel& m, const mjData* d) {
  json cameras = json::object();
  Keys camera_keys(m, mjOBJ_CAMERA);
  for (int c = 0; c < m.ncam; ++c) {
    cameras[camera_keys(c, m.cam_bodyid[c])] = {
        {"index", c},
        {"body", m.cam_bodyid[c] > 0 ? Name(m, mjOBJ_BODY, m.cam_bodyid[c]) : "world"},
        {"mode", CameraModeName(m.cam_mode[c])},
        {"pos", Vec(d->cam_xpos + 3 * c, 3)},
        {"xmat", Vec(d->cam_xmat + 9 * c, 9)},
        {"fovy", m.cam_fovy[c]}};
  }
  return cameras;
}

// The facts of every light: body, mode, pose, shadow and colours.
json LightFacts(const mjModel& m, const mjData* d) {
  json lights = json::object();
  Keys light_keys(m, mjOBJ_LIGHT);
  for (int l = 0; l < m.nlight; ++l) {
    lights[light_keys(l, m.light_bodyid[l])] = {
        {"body", m.light_bodyid[l] > 0 ? Name(m, mjOBJ_BODY, m.light_bodyid[l]) : "world"},
        {"mode", CameraModeName(m.light_mode[l])},
        {"pos", Vec(d->light_xpos + 3 * l, 3)},
        {"dir", Vec(d->light_xdir + 3 * l, 3)},
        {"directional", m.light_directional[l]},
        {"castshadow", m.light_castshadow[l]},
        {"diffuse", Vecf(m.light_diffuse + 3 * l, 3)},
        {"specular", Vecf(m.light_specular + 3 * l, 3)},
        {"ambient", Vecf(m.light_ambient + 3 * l, 3)}};
  }
  return lights;
}

// The facts of every actuator: its joint, gear, ranges and gain/bias settings.
json ActuatorFacts(const mjModel& m) {
  json actuators = json::object();
  Keys actuator_keys(m, mjOBJ_ACTUATOR);
  for (int a = 0; a < m.nu; ++a) {
    const bool joint = m.actuator_trntype[a] == mjTRN_JOINT;
    actuators[actuator_keys(a, -1)] = {
        {"joint", joint ? Name(m, mjOBJ_JOINT, m.actuator_trnid[2 * a]) : ""},
        {"gear", m.actuator_gear[6 * a]},
        {"ctrllimited", m.actuator_ctrllimited[a]},
        {"ctrlrange", Vec(m.actuator_ctrlrange + 2 * a, 2)},
        {"forcelimited", m.actuator_forcelimited[a]},
        {"dyntype", m.actuator_dyntype[a]},
        {"gaintype", m.actuator_gaintype[a]},
        {"biastype", m.actuator_biastype[a]},
        {"gainprm", Vec(m.actuator_gainprm + mjNGAIN * a, 3)},
        {"biasprm", Vec(m.actuator_biasprm + mjNBIAS * a, 3)}};
  }
  return actuators;
}

// The facts of every material: colour, lighting coefficients and whether it has a texture.
json MaterialFacts(const mjModel& m) {
  json materials = json::object();
  for (int i = 0; i < m.nmat; ++i) {
    materials[Name(m, mjOBJ_MATERIAL, i)] = {
        {"rgba", Vecf(m.mat_rgba + 4 * i, 4)}, {"emission", m.mat_emission[i]},
        {"specular", m.mat_specular[i]},       {"shininess", m.mat_shininess[i]},
        {"reflectance", m.mat_reflectance[i]}, {"texrepeat", Vecf(m.mat_texrepeat + 2 * i, 2)},
        {"texuniform", m.mat_texuniform[i]},   {"texture", m.mat_texid[i] >= 0 ? "yes" : "no"}};
  }

  return materials;
}

// The facts of every texture: type and size.
json TextureFacts(const mjModel& m) {
  json textures = json::array();
  for (int i = 0; i < m.ntex; ++i) {
    textures.push_back(
        {{"type", m.tex_type[i]}, {"width", m.tex_width[i]}, {"height", m.tex_height[i]}});
  }
  return textures;
}

}  // namespace

json ModelFacts(const mjModel& m) {
  auto data = MakeData(m);
  if (!data) return {{"error", data.error().message}};
  mjData* d = data->get();
  mj_forward(&m, d);

  json f;
  f["option"] = {{"timestep", m.opt.timestep},
                 {"gravity", Vec(m.opt.gravity, 3)},
                 {"wind", Vec(m.opt.wind, 3)},
                 {"density", m.opt.density},
                 {"viscosity", m.opt.viscosity},
                 {"integrator", m.opt.integrator},
                 {"cone", m.opt.cone},
                 {"jacobian", m.opt.jacobian},
                 {"solver", m.opt.solver},
                 {"iterations", m.opt.iterations},
                 {"tolerance", m.opt.tolerance},
                 {"disableflags", m.opt.disableflags},
                 {"enableflags", m.opt.enableflags}};
  f["sizes"] = {{"nq", m.nq},       {"nv", m.nv},     {"nu", m.nu},
                {"nbody", m.nbody}, {"njnt", m.njnt}, {"ngeom", m.ngeom},
                {"nsite", m.nsite}, {"ncam", m.ncam}, {"nlight", m.nlight}};
  f["statistic"] = {{"extent", m.stat.extent}, {"center", Vec(m.stat.center, 3)}};
  f["visual"] = {{"headlight_ambient", Vecf(m.vis.headlight.ambient, 3)},
                 {"headlight_diffuse", Vecf(m.vis.headlight.diffuse, 3)},
                 {"headlight_specular", Vecf(m.vis.headlight.specular, 3)},
                 {"headlight_active", m.vis.headlight.active},
                 {"znear", m.vis.map.znear},
                 {"zfar", m.vis.map.zfar},
                 {"fovy", m.vis.global.fovy},
                 {"shadowsize", m.vis.quality.shadowsize}};

  f["bodies"] = BodyFacts(m, d);
  f["joints"] = JointFacts(m, d);
  f["geoms"] = GeomFacts(m, d);
  f["sites"] = SiteFacts(m, d);
  f["cameras"] = CameraFacts(m, d);
  f["lights"] = LightFacts(m, d);
  f["actuators"] = ActuatorFacts(m);
  f["materials"] = MaterialFacts(m);
  f["rollout"] = Rollout(m);
  f["textures"] = TextureFacts(m);
  return f;
}

namespace {

void Compare(const json& a, const json& b, const std::string& path, double tol,
             std::vector<std::string>* out) {
  if (a.is_number() && b.is_number()) {
    const double x = a.get<double>(), y = b.get<double>();
    if (std::abs(x - y) > tol * std::max({1.0, std::abs(x), std::abs(y)})) {
      out->push_back(fmt::format("{}: {} vs {}", path, x, y));
    }
    return;
  }
  if (a.type() != b.type()) {
    out->push_back(fmt::format("{}: {} vs {}", path, a.dump(), b.dump()));
    return;
  }
  if (a.is_object()) {
    for (auto it = a.begin(); it != a.end(); ++it) {
      const std::string p = path.empty() ? it.key() : path + "." + it.key();
      if (!b.contains(it.key())) {
        out->push_back(fmt::format("{}: only in ours", p));
      } else {
        Compare(*it, b.at(it.key()), p, tol, out);
      }
    }
    for (auto it = b.begin(); it != b.end(); ++it) {
      if (!a.contains(it.key())) {
        out->push_back(fmt::format("{}: only in the reference",
                                   path.empty() ? it.key() : path + "." + it.key()));
      }
    }
    return;
  }
  if (a.is_array()) {
    if (a.size() != b.size()) {
      out->push_back(fmt::format("{}: {} vs {}", path, a.dump(), b.dump()));
      return;
    }
    for (size_t i = 0; i < a.size(); ++i) {
      Compare(a[i], b[i], fmt::format("{}[{}]", path, i), tol, out);
    }
    return;
  }
  if (a != b) out->push_back(fmt::format("{}: {} vs {}", path, a.dump(), b.dump()));
}

}  // namespace

std::vector<std::string> CompareFacts(const json& ours, const json& reference, double tolerance) {
  std::vector<std::string> out;
  Compare(ours, reference, "", tolerance, &out);
  return out;
}

}  // namespace eh::suites::mujoco
