# The lapnav executable: one subcommand a file, each parsing its options, building the
# appliance's parts and printing (docs/architecture.md "Layers").
add_executable(lapnav main.cpp commands.cpp track_command.cpp sim_command.cpp filter_command.cpp capture_command.cpp
               calibrate_command.cpp register_command.cpp volume_command.cpp run_command.cpp
               record_command.cpp)
target_link_libraries(lapnav PRIVATE appliance record spdlog::spdlog CLI11::CLI11 nlohmann_json::nlohmann_json)
