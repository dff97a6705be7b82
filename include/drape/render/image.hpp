#pragma once
// 8-bit RGBA images, rows top to bottom, and their PNG files (libpng).
#include <cstdint>
#include <filesystem>
#include <stdexcept>
#include <vector>

namespace drape::render {

/// An image or PNG file that cannot be used; what() is one line naming the file.
class ImageError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct Image {
  int width = 0, height = 0;
  std::vector<std::uint8_t> rgba;  ///< width * height * 4 bytes, the top row first

  Image() = default;
  Image(int w, int h);
  std::uint8_t* pixel(int x, int y) { return &rgba[4 * (static_cast<std::size_t>(y) * static_cast<std::size_t>(width) + static_cast<std::size_t>(x))]; }
  const std::uint8_t* pixel(int x, int y) const { return &rgba[4 * (static_cast<std::size_t>(y) * static_cast<std::size_t>(width) + static_cast<std::size_t>(x))]; }
};

void write_png(const std::filesystem::path& file, const Image& image);
Image read_png(const std::filesystem::path& file);

/// Tiles equally sized images into a grid of `columns` columns, left to right then top to bottom,
/// separated by `gap` pixels of `background`.
Image tile(const std::vector<Image>& images, int columns, int gap, std::uint32_t background_rgba);

}  // namespace drape::render
