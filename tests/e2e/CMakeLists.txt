# The whole chain as on a test stand (issue 5): sim -> run -> listen in a private network
# namespace. Its own main() enters the namespace while single-threaded; RUN_SERIAL because the
# three processes take most of the 2-core machine.
add_executable(test_live test_live.cpp)
target_link_libraries(test_live PRIVATE planepose_lcmtypes PkgConfig::LCM planepose_test_netns
                                        GTest::gtest nlohmann_json::nlohmann_json)
target_include_directories(test_live PRIVATE ${PROJECT_SOURCE_DIR}/tests)
target_compile_definitions(test_live PRIVATE PLANEPOSE_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                             PLANEPOSE_BINARY="$<TARGET_FILE:planepose>")
add_dependencies(test_live planepose)
gtest_discover_tests(test_live DISCOVERY_TIMEOUT 60
                     PROPERTIES TIMEOUT 120 RUN_SERIAL TRUE SKIP_REGULAR_EXPRESSION "\\[  SKIPPED \\]"
                                LABELS live)
