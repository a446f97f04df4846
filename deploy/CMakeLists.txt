# The demo: the whole simulated pipeline as real processes on a real bus.
add_library(mocap_demo STATIC demo/live_scorer.cc demo/calibration_trial.cc)
target_link_libraries(mocap_demo PUBLIC mocap_sim mocap_formats mocap_model mocap_runtime)
add_executable(mocap-demo demo/demo_main.cc)
target_link_libraries(mocap-demo PRIVATE mocap_demo CLI11::CLI11 nlohmann_json::nlohmann_json)
