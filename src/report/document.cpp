#include "document.hpp"

#include <drape/io/mesh_io.hpp>

#include <fstream>
#include <iterator>
#include <stdexcept>

namespace drape::report {
namespace fs = std::filesystem;
namespace {

std::string read_bytes(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw std::runtime_error(file.string() + ": cannot read the image for the report");
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

std::string base64(const std::string& bytes) {
  static constexpr char alphabet[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((bytes.size() + 2) / 3 * 4);
  for (std::size_t i = 0; i < bytes.size(); i += 3) {
    const std::size_t left = bytes.size() - i;  // 1, 2, or 3 and more
    std::uint32_t chunk = static_cast<std::uint32_t>(static_cast<unsigned char>(bytes[i])) << 16;
    if (left > 1) chunk |= static_cast<std::uint32_t>(static_cast<unsigned char>(bytes[i + 1])) << 8;
    if (left > 2) chunk |= static_cast<unsigned char>(bytes[i + 2]);
    out += alphabet[(chunk >> 18) & 63u];
    out += alphabet[(chunk >> 12) & 63u];
    out += left > 1 ? alphabet[(chunk >> 6) & 63u] : '=';
    out += left > 2 ? alphabet[chunk & 63u] : '=';
  }
  return out;
}

/// HTML-escapes text and turns `code` spans into <code> elements.
std::string inline_html(const std::string& text) {
  std::string out;
  bool code = false;
  for (char c : text) {
    switch (c) {
      case '`': out += code ? "</code>" : "<code>"; code = !code; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '&': out += "&amp;"; break;
      default: out += c;
    }
  }
  if (code) out += "</code>";
  return out;
}

std::string markdown_cell(const std::string& text) {
  std::string out;
  for (char c : text) out += c == '|' ? std::string("\\|") : std::string(1, c);
  return out;
}

}  // namespace

void Document::write_markdown(const fs::path& file) const {
  std::string out;
  for (const Block& b : blocks_) {
    switch (b.kind) {
      case Block::Kind::Heading:
        out.append(static_cast<std::size_t>(b.level), '#').append(" ").append(b.text).append("\n\n");
        break;
      case Block::Kind::Paragraph: out.append(b.text).append("\n\n"); break;
      case Block::Kind::Table:
        for (std::size_t r = 0; r < b.rows.size(); ++r) {
          out += "|";
          for (const std::string& cell : b.rows[r]) out.append(" ").append(markdown_cell(cell)).append(" |");
          out += "\n";
          if (r == 0) {
            out += "|";
            for (std::size_t c = 0; c < b.rows[0].size(); ++c) out += c == 0 ? " --- |" : " ---: |";
            out += "\n";
          }
        }
        out += "\n";
        break;
      case Block::Kind::Image:
        out += "![" + b.text + "](" + fs::relative(b.image, file.parent_path()).generic_string() + ")\n\n*" + b.text +
               "*\n\n";
        break;
    }
  }
  io::write_file_atomic(file, out);
}

void Document::write_html(const fs::path& file, const std::string& title) const {
  std::string out = "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>" + inline_html(title) +
                    "</title>\n<style>body{font-family:sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;"
                    "color:#222}table{border-collapse:collapse;margin:1em 0}td,th{border:1px solid #bbb;padding:"
                    "3px 8px}td{text-align:right}td:first-child{text-align:left}th{background:#eee}img{max-width:"
                    "100%}figure{margin:1em 0}figcaption{color:#555;font-size:90%}code{background:#f3f3f3}</style>"
                    "</head><body>\n";
  for (const Block& b : blocks_) {
    switch (b.kind) {
      case Block::Kind::Heading: {
        const std::string level = std::to_string(b.level);
        out.append("<h").append(level).append(">").append(inline_html(b.text)).append("</h").append(level).append(">\n");
        break;
      }
      case Block::Kind::Paragraph: out += "<p>" + inline_html(b.text) + "</p>\n"; break;
      case Block::Kind::Table:
        out += "<table>\n";
        for (std::size_t r = 0; r < b.rows.size(); ++r) {
          out += "<tr>";
          for (const std::string& cell : b.rows[r]) out += (r == 0 ? "<th>" : "<td>") + inline_html(cell) + (r == 0 ? "</th>" : "</td>");
          out += "</tr>\n";
        }
        out += "</table>\n";
        break;
      case Block::Kind::Image:
        out += "<figure><img alt=\"" + inline_html(b.text) + "\" src=\"data:image/png;base64," +
               base64(read_bytes(b.image)) + "\"><figcaption>" + inline_html(b.text) + "</figcaption></figure>\n";
        break;
    }
  }
  out += "</body></html>\n";
  io::write_file_atomic(file, out);
}

}  // namespace drape::report
