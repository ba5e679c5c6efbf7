# Environments: MuJoCo control-suite tasks rendered offscreen through OSMesa, behind the
# Environment interface. MuJoCo and OSMesa stay PRIVATE so dependants see only the interface;
# EGL must never be linked here (MuJoCo's GL loader would pick it over OSMesa).
add_library(eh_suites STATIC
  builtin_tasks.cc
  registry.cc
  dmc/randomise.cc
  pixel_stats.cc
  env_options.cc
  tolerance.cc
  frame_stack.cc
  mujoco/error_trap.cc
  mujoco/model.cc
  mujoco/model_facts.cc
  render/osmesa_context.cc
  render/gl_settings.cc
  render/renderer.cc
  distractor/video_library.cc
  distractor/clip_decoder.cc
  distractor/compositing.cc
  camera/centring.cc
  dmc/common_look.cc
  dmc/dmc_task.cc
  dmc/cartpole.cc
  dmc/cheetah.cc
  dmc/walker.cc
  dmc/hopper.cc
  dmc/reacher.cc
  dmc/finger.cc
  dmc/ball_in_cup.cc
  arcade/arcade_env.cc
  arcade/asterix.cc
  arcade/breakout.cc
  arcade/freeway.cc
  arcade/seaquest.cc
  arcade/space_invaders.cc
  arcade/planner.cc)
embed_text_file(eh_suites kAtariNormalisationCsv
                ${CMAKE_CURRENT_SOURCE_DIR}/data/atari100k_random_human.csv)
target_link_libraries(eh_suites
  PUBLIC eh_categories eh_common
  PRIVATE mujoco::mujoco ${CMAKE_DL_LIBS})
# OSMesa's header only: the library is dlopen'ed by the first rendering context
# (render/osmesa_context.cc), so processes that never render never load it (and LLVM behind it).
target_include_directories(eh_suites SYSTEM PRIVATE ${OSMESA_INCLUDE_DIRS})
find_library(EVALHARNESS_OSMESA_PATH NAMES OSMesa HINTS ${OSMESA_LIBRARY_DIRS} REQUIRED)
get_filename_component(EVALHARNESS_OSMESA_REAL "${EVALHARNESS_OSMESA_PATH}" REALPATH)
target_compile_definitions(eh_suites PRIVATE EVALHARNESS_OSMESA_LIBRARY="${EVALHARNESS_OSMESA_REAL}")
target_link_libraries(eh_suites PRIVATE nlohmann_json::nlohmann_json)
evalharness_warnings(eh_suites)

# Natural-video clips are decoded by the module libeh_video.so (OpenCV: decoding and resizing
# only; never highgui, which would bring GUI/GL toolkits, and never EGL), loaded on first use
# and written beside the binary.
add_library(eh_video MODULE distractor/clip_decoder_module.cc)
target_link_libraries(eh_video PRIVATE eh_common opencv_core opencv_imgproc opencv_videoio)
target_link_options(eh_video PRIVATE -Wl,--exclude-libs,ALL)
target_include_directories(eh_video SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
target_compile_definitions(eh_video PRIVATE EVALHARNESS_BUILD_ID="${EVALHARNESS_BUILD_ID}")
set_target_properties(eh_video PROPERTIES CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON
                                          LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/harness)
evalharness_warnings(eh_video)
install(TARGETS eh_video LIBRARY DESTINATION ${EVALHARNESS_INSTALL_MODULE_SUBDIR})
