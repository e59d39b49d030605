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
  src/portable_rng.cpp
  src/brightness.cpp
  src/velocity.cpp
  src/step.cpp
  src/kernels.cpp
)
# Both clones of the kernels must round alike: no fused multiply-add contraction.
set_source_files_properties(src/kernels.cpp PROPERTIES COMPILE_OPTIONS "-ffp-contract=off;-Wno-psabi")
target_include_directories(reach_core PUBLIC include)
target_link_libraries(reach_core PUBLIC Eigen3::Eigen)
