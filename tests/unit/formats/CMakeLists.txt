mocap_add_test(NAME formats_c3d_test SOURCES c3d_test.cc LIBS mocap_formats)
mocap_add_test(NAME formats_c3d_real_data_test SOURCES c3d_real_data_test.cc LIBS mocap_formats)
mocap_add_test(NAME formats_c3d_robustness_test SOURCES c3d_robustness_test.cc LIBS mocap_formats)
mocap_add_test(NAME formats_mocap_c3d_tool_test SOURCES mocap_c3d_tool_test.cc
               LIBS mocap_formats nlohmann_json::nlohmann_json)
add_dependencies(formats_mocap_c3d_tool_test mocap-c3d)
mocap_add_test(NAME formats_trc_test SOURCES trc_test.cc LIBS mocap_formats)
mocap_add_test(NAME formats_bvh_test SOURCES bvh_test.cc LIBS mocap_formats)
