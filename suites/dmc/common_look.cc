#include "suites/dmc/common_look.h"

namespace eh::suites::dmc {
namespace {

// Headlight, shadow map size, skybox, checker floor and the four task materials, with the
// numbers dm_control's shared includes use.
constexpr const char* kCommonLook = R"(
  <visual>
    <headlight ambient=".4 .4 .4" diffuse=".8 .8 .8" specular=".1 .1 .1"/>
    <map znear=".01"/>
    <quality shadowsize="2048"/>
  </visual>
  <asset>
    <texture name="sky" type="skybox" builtin="gradient" rgb1=".4 .6 .8" rgb2="0 0 0"
             width="800" height="800" mark="random" markrgb="1 1 1"/>
    <texture name="checker" type="2d" builtin="checker" rgb1=".1 .2 .3" rgb2=".2 .3 .4"
             width="300" height="300" mark="edge" markrgb=".2 .3 .4"/>
    <material name="grid" texture="checker" texrepeat="1 1" texuniform="true" reflectance=".2"/>
    <material name="self" rgba=".7 .5 .3 1"/>
    <material name="effector" rgba=".7 .4 .2 1"/>
    <material name="decoration" rgba=".3 .5 .7 1"/>
    <material name="target" rgba=".6 .3 .3 1"/>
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
