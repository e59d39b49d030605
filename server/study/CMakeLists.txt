# OpenCV's drawing functions (core + imgproc), found directly: Debian's CMake config for OpenCV
# comes only with libopencv-dev, which pulls in every module. The PNG encoding is src/png.cpp's
# own (zlib); imgcodecs is only for the test that decodes the figures independently.
find_package(ZLIB REQUIRED)
find_path(REACH_OPENCV_INCLUDE opencv2/imgproc.hpp PATH_SUFFIXES opencv4 REQUIRED)
find_library(REACH_OPENCV_CORE opencv_core REQUIRED)
find_library(REACH_OPENCV_IMGPROC opencv_imgproc REQUIRED)
add_library(reach_opencv_drawing INTERFACE)
target_include_directories(reach_opencv_drawing SYSTEM INTERFACE ${REACH_OPENCV_INCLUDE})
target_link_libraries(reach_opencv_drawing INTERFACE ${REACH_OPENCV_IMGPROC} ${REACH_OPENCV_CORE})
find_library(REACH_OPENCV_IMGCODECS opencv_imgcodecs REQUIRED)
add_library(reach_opencv_decoding INTERFACE)
target_link_libraries(reach_opencv_decoding INTERFACE reach_opencv_drawing ${REACH_OPENCV_IMGCODECS})

# reach_study: the paper's experiment on a cohort (protocol runner), its tables, statistics
# (RM-ANOVA, paired t-tests), SVG and PNG figures (OpenCV drawing in src/png.cpp only) and
# report.md. The analysis half needs only tables of trials, so it runs on recorded sessions of
# real people as well.
add_library(reach_study
  src/stats.cpp
  src/tables.cpp
  src/analysis.cpp
  src/protocol.cpp
  src/svg.cpp
  src/png.cpp
  src/report.cpp
  src/gaze.cpp
  src/sweep.cpp)
target_include_directories(reach_study PUBLIC include)
target_link_libraries(reach_study PUBLIC reach_task reach_calib reach_eeg reach_sim reach_core
  PRIVATE nlohmann_json::nlohmann_json reach_opencv_drawing ZLIB::ZLIB)
