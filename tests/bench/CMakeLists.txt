# Google Benchmark binaries in build/bin. Benchmarks measure; nothing gates on them.

# Bus: our publisher/subscriber against raw cppzmq (services/runtime).
mocap_add_benchmark(NAME bench_bus SOURCES bench_bus.cc LIBS mocap_runtime)

# Skeleton tracking: frames of 1, 4 and 8 actors (sim walk, 10 % ghosts), and the clique step with
# our bitset solver against libcliquer on the same association graphs (skeleton_tracker).
mocap_add_benchmark(NAME bench_tracker SOURCES bench_tracker.cc
  LIBS mocap_tracker mocap_tracker_cliquer mocap_sim)
mocap_add_benchmark(NAME bench_calibrator SOURCES bench_calibrator.cc
  LIBS mocap_calibrator mocap_calibrator_test_data)
