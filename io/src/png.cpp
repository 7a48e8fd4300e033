#include "lapnav/io/png.hpp"

#include <png.h>

#include <cstring>

namespace lapnav::io {

core::Status write_png_rgb(const std::string& path, std::uint32_t w, std::uint32_t h,
                           std::span<const std::uint8_t> rgb) {
  if (rgb.size() < static_cast<std::size_t>(w) * h * 3)
    return core::invalid(path + ": image data shorter than " + std::to_string(w) + "x" + std::to_string(h) + " RGB");
  png_image image;
  std::memset(&image, 0, sizeof image);
  image.version = PNG_IMAGE_VERSION;
  image.width = w;
  image.height = h;
  image.format = PNG_FORMAT_RGB;
  if (!png_image_write_to_file(&image, path.c_str(), 0, rgb.data(), 0, nullptr))
    return core::invalid("cannot write " + path + ": " + image.message);
  return {};
}

core::Result<RgbImage> read_png_rgb(const std::string& path) {
  png_image image;
  std::memset(&image, 0, sizeof image);
  image.version = PNG_IMAGE_VERSION;
  if (!png_image_begin_read_from_file(&image, path.c_str()))
    return core::invalid("cannot read " + path + ": " + image.message);
  image.format = PNG_FORMAT_RGB;
  RgbImage out{image.width, image.height, std::vector<std::uint8_t>(PNG_IMAGE_SIZE(image))};
  if (!png_image_finish_read(&image, nullptr, out.rgb.data(), 0, nullptr)) {
    png_image_free(&image);
    return core::invalid("cannot read " + path + ": " + image.message);
  }
  return out;
}

}  // namespace lapnav::io
