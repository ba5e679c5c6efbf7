# Every third-party dependency, found once here; the folders' CMakeLists.txt only link the
# imported targets (created at the top level, so every folder sees them).
find_package(mujoco 2.2 REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(OSMESA REQUIRED IMPORTED_TARGET osmesa)    # header here; dlopen'ed at run time
pkg_check_modules(SQLITE3 REQUIRED IMPORTED_TARGET sqlite3)
pkg_check_modules(CAIRO REQUIRED IMPORTED_TARGET cairo)      # report figures, contact-sheet PNGs
find_package(SQLiteCpp REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(fmt REQUIRED)
find_package(CLI11 REQUIRED)
find_package(tl-expected REQUIRED)
find_package(Threads REQUIRED)
find_package(ZLIB REQUIRED)  # CRC-32 of the learners' checkpoint files
# OpenCV: the video module decodes clips (core, imgproc, videoio); the contact-sheet test reads
# PNGs back (imgcodecs). Never highgui, which would bring GUI/GL toolkits.
find_package(OpenCV REQUIRED COMPONENTS core imgproc videoio imgcodecs)
# libtorch (Debian's libtorch-dev, or a CUDA build via -DCMAKE_PREFIX_PATH=/path/to/libtorch) for
# the learning agents; without it they are not registered (`list agents` says so).
find_package(Torch QUIET)
option(EVALHARNESS_WITH_TORCH "Build the libtorch agents (sac, baseline, ...)" ${Torch_FOUND})
if(EVALHARNESS_WITH_TORCH AND NOT Torch_FOUND)
  find_package(Torch REQUIRED)
endif()
if(EVALHARNESS_BUILD_TESTS)
  find_package(GTest REQUIRED)
endif()
if(EVALHARNESS_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
endif()
