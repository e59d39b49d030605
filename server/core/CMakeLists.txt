add_library(reach_core
  src/errors.cpp
  src/filter.cpp
  src/cca.cpp
  src/psd.cpp
  src/decoder.cpp
  src/fbcca.cpp
  src/trca.cpp
  src/itr.cpp
  src/online.cpp
  src/gmm.cpp
  src/brightness.cpp
  src/velocity.cpp
)
target_include_directories(reach_core PUBLIC include)
target_link_libraries(reach_core PUBLIC Eigen3::Eigen)
