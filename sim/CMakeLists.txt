# reach_sim: the UR5 model (URDF via liburdfdom), the Bullet world (double precision), the
# Cartesian velocity controller and the robot adapters. Bullet and urdfdom stay PRIVATE: the
# public headers use Eigen only.
pkg_check_modules(BULLET REQUIRED IMPORTED_TARGET bullet-float64)
pkg_check_modules(URDFDOM REQUIRED IMPORTED_TARGET urdfdom)

add_library(reach_sim
  src/board.cpp
  src/follow.cpp
  src/kinematics.cpp
  src/model.cpp
  src/robot_arm.cpp
  src/robot_factory.cpp
  src/sim_arm.cpp
  src/sim_control.cpp
  src/sim_world.cpp
  src/joint_motor.cpp
  src/ur_script_arm.cpp)
target_include_directories(reach_sim PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(reach_sim PUBLIC reach_core Eigen3::Eigen PRIVATE PkgConfig::BULLET PkgConfig::URDFDOM)
target_compile_definitions(reach_sim PRIVATE REACH_SIM_URDF_DIR="${CMAKE_CURRENT_SOURCE_DIR}/urdf")
