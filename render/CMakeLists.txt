# GL ES 3 through EGL only (docs/architecture.md "Layers"): Debian's libegl-dev and libgles-dev (glvnd),
# Mesa's llvmpipe behind them here.
pkg_check_modules(EGL REQUIRED IMPORTED_TARGET egl)
pkg_check_modules(GLES REQUIRED IMPORTED_TARGET glesv2)
# Desktop windows on X11 (Debian's libx11-dev).
pkg_check_modules(X11 REQUIRED IMPORTED_TARGET GLOBAL x11)  # GLOBAL: its test reads the window back
# The HUD's text (Debian's libfreetype-dev; the font from fonts-dejavu-core).
pkg_check_modules(FREETYPE REQUIRED IMPORTED_TARGET GLOBAL freetype2)  # GLOBAL: its test reads FreeType too
add_library(render src/egl_context.cpp src/x11_window.cpp src/gl_objects.cpp src/render_target.cpp src/camera_projection.cpp src/video_layer.cpp
            src/volume_layer.cpp src/empty_space.cpp src/volume_image.cpp src/sliced_volume_layer.cpp src/label_layer.cpp src/mesh_buffers.cpp src/hud_layer.cpp src/scene.cpp)
target_include_directories(render PUBLIC include)
target_link_libraries(render PUBLIC core camera core_mesh PkgConfig::EGL PkgConfig::GLES PRIVATE PkgConfig::FREETYPE PkgConfig::X11)
