mocap_add_test(NAME runtime_test
  SOURCES bus_test.cc clock_test.cc config_test.cc endpoint_test.cc service_test.cc
          topic_types_test.cc frame_pacer_test.cc live_playback_test.cc
  LIBS mocap_runtime)
