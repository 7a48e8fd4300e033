add_executable(lapnav main.cpp track_command.cpp sim_command.cpp filter_command.cpp capture_command.cpp yaml_fields.cpp tracker_config.cpp filter_config.cpp device_uri.cpp)
target_include_directories(lapnav PRIVATE .)
target_link_libraries(lapnav PRIVATE emtracker camera sim io hal yaml-cpp spdlog::spdlog CLI11::CLI11)
