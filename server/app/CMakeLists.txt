add_executable(reach main.cpp cli_parse.cpp eval_command.cpp arm_command.cpp speed_command.cpp calibrate_command.cpp cohort_command.cpp serve_command.cpp experiment_command.cpp study_from_store.cpp export_command.cpp)
target_compile_definitions(reach PRIVATE REACH_VERSION="${PROJECT_VERSION}")
target_link_libraries(reach PRIVATE reach_service reach_study reach_calib reach_sim reach_eval reach_eeg reach_core CLI11::CLI11 nlohmann_json::nlohmann_json)
