# Pure computation, no I/O (DESIGN.md). For now: the types every layer above shares.
add_library(core INTERFACE)
target_include_directories(core INTERFACE include)
target_link_libraries(core INTERFACE Eigen3::Eigen)
