#include <drape/render/image.hpp>

#include <png.h>

#include <algorithm>

namespace drape::render {

Image::Image(int w, int h) : width(w), height(h), rgba(4 * static_cast<std::size_t>(w) * static_cast<std::size_t>(h), 0) {}

void write_png(const std::filesystem::path& file, const Image& image) {
  png_image png{};
  png.version = PNG_IMAGE_VERSION;
  png.width = static_cast<png_uint_32>(image.width);
  png.height = static_cast<png_uint_32>(image.height);
  png.format = PNG_FORMAT_RGBA;
  if (!png_image_write_to_file(&png, file.c_str(), 0, image.rgba.data(), 0, nullptr))
    throw ImageError(file.string() + ": cannot write the PNG: " + png.message);
}

Image read_png(const std::filesystem::path& file) {
  png_image png{};
  png.version = PNG_IMAGE_VERSION;
  if (!png_image_begin_read_from_file(&png, file.c_str()))
    throw ImageError(file.string() + ": not a readable PNG: " + png.message);
  png.format = PNG_FORMAT_RGBA;
  Image image(static_cast<int>(png.width), static_cast<int>(png.height));
  if (!png_image_finish_read(&png, nullptr, image.rgba.data(), 0, nullptr))
    throw ImageError(file.string() + ": cannot decode the PNG: " + png.message);
  return image;
}

Image tile(const std::vector<Image>& images, int columns, int gap, std::uint32_t background_rgba) {
  if (images.empty() || columns < 1) return {};
  const int w = images.front().width, h = images.front().height;
  const int n = static_cast<int>(images.size());
  const int cols = std::min(columns, n), rows = (n + cols - 1) / cols;
  Image out(cols * w + (cols - 1) * gap, rows * h + (rows - 1) * gap);
  for (int y = 0; y < out.height; ++y)
    for (int x = 0; x < out.width; ++x)
      for (int c = 0; c < 4; ++c) out.pixel(x, y)[c] = static_cast<std::uint8_t>((background_rgba >> (24 - 8 * c)) & 0xffu);
  for (int k = 0; k < n; ++k) {
    const Image& src = images[static_cast<std::size_t>(k)];
    if (src.width != w || src.height != h) throw ImageError("tile: images of different sizes");
    const int x0 = (k % cols) * (w + gap), y0 = (k / cols) * (h + gap);
    for (int y = 0; y < h; ++y) std::copy_n(src.pixel(0, y), 4 * w, out.pixel(x0, y0 + y));
  }
  return out;
}

}  // namespace drape::render
