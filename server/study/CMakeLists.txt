# cairo draws the figures and writes them, as SVG through its SVG surface and as PNG through its
# PNG writer (libpng); its text goes through fontconfig and FreeType.
pkg_check_modules(CAIRO REQUIRED IMPORTED_TARGET cairo)
# OpenCV's PNG decoder (core + imgcodecs, found directly: Debian's CMake config for OpenCV comes
# only with libopencv-dev, which pulls in every module) for the test that reads the figures back
# with a reader other than the writer's. No library of the project links OpenCV.
find_path(REACH_OPENCV_INCLUDE opencv2/imgcodecs.hpp PATH_SUFFIXES opencv4 REQUIRED)
find_library(REACH_OPENCV_CORE opencv_core REQUIRED)
find_library(REACH_OPENCV_IMGCODECS opencv_imgcodecs REQUIRED)
add_library(reach_opencv_decoding INTERFACE)
target_include_directories(reach_opencv_decoding SYSTEM INTERFACE ${REACH_OPENCV_INCLUDE})
target_link_libraries(reach_opencv_decoding INTERFACE ${REACH_OPENCV_IMGCODECS} ${REACH_OPENCV_CORE})

# reach_study: the paper's experiment on a cohort (protocol runner), its tables, statistics
# (RM-ANOVA, paired t-tests), SVG and PNG figures (cairo, in src/render.cpp only) and
# report.md. The analysis half needs only tables of trials, so it runs on recorded sessions of
# real people as well.
add_library(reach_study
  src/stats.cpp
  src/tables.cpp
  src/analysis.cpp
  src/protocol.cpp
  src/svg.cpp
  src/render.cpp
  src/report.cpp
  src/report_checks.cpp
  src/report_figures.cpp
  src/gaze.cpp
  src/sweep.cpp)
target_include_directories(reach_study PUBLIC include)
target_link_libraries(reach_study PUBLIC reach_task reach_calib reach_eeg reach_sim reach_core
  PRIVATE nlohmann_json::nlohmann_json PkgConfig::CAIRO)
