#pragma once
// A report as a list of blocks, written once as Markdown (images linked) and once as a
// self-contained HTML page (images embedded as base64), so both always say the same.
// Text may hold `code` spans, the only inline markup the writers translate.
#include <filesystem>
#include <string>
#include <vector>

namespace drape::report {

struct Block {
  enum class Kind { Heading, Paragraph, Table, Image } kind;
  int level = 0;                               ///< headings: 1..4
  std::string text;                            ///< heading, paragraph, image caption
  std::vector<std::vector<std::string>> rows;  ///< tables: the first row is the header
  std::filesystem::path image;                 ///< absolute or relative to the working directory
};

class Document {
 public:
  void heading(int level, std::string text) { blocks_.push_back({Block::Kind::Heading, level, std::move(text), {}, {}}); }
  void paragraph(std::string text) { blocks_.push_back({Block::Kind::Paragraph, 0, std::move(text), {}, {}}); }
  void table(std::vector<std::vector<std::string>> rows) { blocks_.push_back({Block::Kind::Table, 0, {}, std::move(rows), {}}); }
  void image(std::filesystem::path file, std::string caption) {
    blocks_.push_back({Block::Kind::Image, 0, std::move(caption), {}, std::move(file)});
  }

  /// Markdown with image links relative to the folder of `file`.
  void write_markdown(const std::filesystem::path& file) const;
  /// One HTML file that needs nothing else: images are embedded.
  void write_html(const std::filesystem::path& file, const std::string& title) const;

 private:
  std::vector<Block> blocks_;
};

}  // namespace drape::report
