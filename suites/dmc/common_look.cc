#include "suites/dmc/common_look.h"

namespace eh::suites::dmc {
namespace {

// Headlight, shadow map size, skybox, checker floor and the task materials, named and numbered
// as dm_control's shared includes (suite/common/visual.xml, skybox.xml, materials.xml) define
// them, so every task's compiled look equals dm_control's. The *_default / *_highlight variants
// are what dm_control's tasks swap in on events; they are defined so the material tables match.
constexpr const char* kCommonLook = R"(
  <visual>
    <headlight ambient=".4 .4 .4" diffuse=".8 .8 .8" specular=".1 .1 .1"/>
    <map znear=".01"/>
    <quality shadowsize="2048"/>
  </visual>
  <asset>
    <texture name="skybox" type="skybox" builtin="gradient" rgb1=".4 .6 .8" rgb2="0 0 0"
             width="800" height="800" mark="random" markrgb="1 1 1"/>
    <texture name="grid" type="2d" builtin="checker" rgb1=".1 .2 .3" rgb2=".2 .3 .4"
             width="300" height="300" mark="edge" markrgb=".2 .3 .4"/>
    <material name="grid" texture="grid" texrepeat="1 1" texuniform="true" reflectance=".2"/>
    <material name="self" rgba=".7 .5 .3 1"/>
    <material name="self_default" rgba=".7 .5 .3 1"/>
    <material name="self_highlight" rgba="0 .5 .3 1"/>
    <material name="effector" rgba=".7 .4 .2 1"/>
    <material name="effector_default" rgba=".7 .4 .2 1"/>
    <material name="effector_highlight" rgba="0 .5 .3 1"/>
    <material name="decoration" rgba=".3 .5 .7 1"/>
    <material name="eye" rgba="0 .2 1 1"/>
    <material name="target" rgba=".6 .3 .3 1"/>
    <material name="target_default" rgba=".6 .3 .3 1"/>
    <material name="target_highlight" rgba=".6 .3 .3 .4"/>
    <material name="site" rgba=".5 .5 .5 .3"/>
  </asset>
)";

}  // namespace

std::string WithCommonLook(const std::string& model_name, const std::string& task_body) {
  std::string xml;
  xml.reserve(task_body.size() + 1024);
  xml += "<mujoco model=\"";
  xml += model_name;
  xml += "\">";
  xml += kCommonLook;
  xml += task_body;
  xml += "</mujoco>\n";
  return xml;
}

}  // namespace eh::suites::dmc
