"""The test suite: a package, so its helpers (ros_harness, scenes_for_tests) import
relatively and nothing edits sys.path."""
