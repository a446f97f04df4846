# End-to-end: the demo (deploy/demo) as a user runs it, every process real.
mocap_add_test(NAME demo_e2e_test SOURCES demo_e2e_test.cc LIBS nlohmann_json::nlohmann_json)
add_dependencies(demo_e2e_test mocap-demo mocap-sim mocap-calibrator mocap-tracker)
