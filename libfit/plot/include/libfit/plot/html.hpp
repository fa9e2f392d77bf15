// A self-contained HTML document: inline CSS (screen and print), images
// embedded as base64 data URIs, no scripts, no external files (a report to
// hand to a customer).
#pragma once

#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace libfit::plot {

std::string HtmlEscape(std::string_view s);
std::string Base64(std::span<const unsigned char> bytes);

class HtmlDocument {
 public:
  explicit HtmlDocument(std::string title);
  void Heading(const std::string& text, int level = 2);  // level 1..4
  // <section id=...> with an <h2>; a printed page starts at each (print stylesheet).
  void BeginSection(const std::string& id, const std::string& heading);
  void EndSection();
  void Paragraph(const std::string& text);
  void Preformatted(const std::string& text);
  // A table; cells are text (escaped). numeric_columns: right-aligned columns.
  // Wrapped in a box that scrolls sideways when the table is wider than the page.
  void Table(const std::vector<std::string>& header, const std::vector<std::vector<std::string>>& rows,
             const std::string& caption = {}, const std::vector<bool>& numeric_columns = {});
  void ImagePng(std::span<const unsigned char> png, const std::string& alt, const std::string& caption = {});
  // Same, caption_html is trusted markup of the caller.
  void ImagePngHtml(std::span<const unsigned char> png, const std::string& alt, const std::string& caption_html);
  void Raw(const std::string& html);  // trusted markup of the caller

  std::string Render() const;
  // Writes atomically (tmp + rename); throws libfit::io::InputError.
  void Write(const std::string& path) const;

 private:
  std::string title_, body_;
  int open_sections_ = 0;
};

}  // namespace libfit::plot
