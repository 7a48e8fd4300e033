# Session recordings (docs/recording.md): the recorder's thread and queue over io's MCAP writer,
# the streams' message encodings, and what `lapnav record` reports of a recording.
add_library(record src/session_recorder.cpp src/video_messages.cpp src/tracker_messages.cpp
            src/recording_serial_port.cpp src/recording_info.cpp src/csv_export.cpp src/software_version.cpp)
target_include_directories(record PUBLIC include)
target_link_libraries(record PUBLIC io camera hal core Threads::Threads PRIVATE nlohmann_json::nlohmann_json)
# What a recording names as its software: the version, and the commit at configure time.
execute_process(COMMAND git describe --always --dirty WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}
                OUTPUT_VARIABLE lapnav_commit OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
if(NOT lapnav_commit)
  set(lapnav_commit "unknown commit")
endif()
set_source_files_properties(src/software_version.cpp PROPERTIES COMPILE_DEFINITIONS
                            "LAPNAV_VERSION=\"${PROJECT_VERSION}\";LAPNAV_COMMIT=\"${lapnav_commit}\"")
