#include "libfit/plot/html.hpp"

#include <algorithm>

#include "libfit/io/output_set.hpp"

namespace libfit::plot {

std::string HtmlEscape(std::string_view s) {
  std::string out;
  out.reserve(s.size());
  for (char c : s) {
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      case '\'': out += "&#39;"; break;
      default: out += c;
    }
  }
  return out;
}

std::string Base64(std::span<const unsigned char> b) {
  static constexpr char kAlphabet[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((b.size() + 2) / 3 * 4);
  std::size_t i = 0;
  for (; i + 2 < b.size(); i += 3) {
    const unsigned v = (unsigned{b[i]} << 16) | (unsigned{b[i + 1]} << 8) | b[i + 2];
    out += kAlphabet[(v >> 18) & 63];
    out += kAlphabet[(v >> 12) & 63];
    out += kAlphabet[(v >> 6) & 63];
    out += kAlphabet[v & 63];
  }
  if (i + 1 == b.size()) {
    const unsigned v = unsigned{b[i]} << 16;
    out += kAlphabet[(v >> 18) & 63];
    out += kAlphabet[(v >> 12) & 63];
    out += "==";
  } else if (i + 2 == b.size()) {
    const unsigned v = (unsigned{b[i]} << 16) | (unsigned{b[i + 1]} << 8);
    out += kAlphabet[(v >> 18) & 63];
    out += kAlphabet[(v >> 12) & 63];
    out += kAlphabet[(v >> 6) & 63];
    out += '=';
  }
  return out;
}

HtmlDocument::HtmlDocument(std::string title) : title_(std::move(title)) {}

void HtmlDocument::Heading(const std::string& text, int level) {
  const std::string l = std::to_string(std::clamp(level, 1, 4));
  body_ += "<h" + l + ">" + HtmlEscape(text) + "</h" + l + ">\n";
}

void HtmlDocument::Paragraph(const std::string& text) { body_ += "<p>" + HtmlEscape(text) + "</p>\n"; }

void HtmlDocument::Preformatted(const std::string& text) { body_ += "<pre>" + HtmlEscape(text) + "</pre>\n"; }

void HtmlDocument::Table(const std::vector<std::string>& header, const std::vector<std::vector<std::string>>& rows,
                         const std::string& caption, const std::vector<bool>& numeric) {
  auto cls = [&](std::size_t c) { return c < numeric.size() && numeric[c] ? " class=\"num\"" : ""; };
  body_ += "<table>\n";
  if (!caption.empty()) body_ += "<caption>" + HtmlEscape(caption) + "</caption>\n";
  if (!header.empty()) {
    body_ += "<thead><tr>";
    for (std::size_t c = 0; c < header.size(); ++c) body_ += std::string("<th") + cls(c) + ">" + HtmlEscape(header[c]) + "</th>";
    body_ += "</tr></thead>\n";
  }
  body_ += "<tbody>\n";
  for (const auto& r : rows) {
    body_ += "<tr>";
    for (std::size_t c = 0; c < r.size(); ++c) body_ += std::string("<td") + cls(c) + ">" + HtmlEscape(r[c]) + "</td>";
    body_ += "</tr>\n";
  }
  body_ += "</tbody></table>\n";
}

void HtmlDocument::ImagePng(std::span<const unsigned char> png, const std::string& alt, const std::string& caption) {
  body_ += "<figure><img alt=\"" + HtmlEscape(alt) + "\" src=\"data:image/png;base64," + Base64(png) + "\">";
  if (!caption.empty()) body_ += "<figcaption>" + HtmlEscape(caption) + "</figcaption>";
  body_ += "</figure>\n";
}

void HtmlDocument::Raw(const std::string& html) { body_ += html; }

std::string HtmlDocument::Render() const {
  // One look with the PNGs: same greys, the series blue and orange.
  static constexpr const char* kCss =
      "body{font-family:'DejaVu Sans',Helvetica,Arial,sans-serif;color:#232323;max-width:1240px;margin:24px auto;"
      "padding:0 16px;line-height:1.45}"
      "h1{font-size:1.6em;border-bottom:2px solid #1f77b4;padding-bottom:6px}"
      "h2{font-size:1.25em;margin-top:1.8em;border-bottom:1px solid #ddd;padding-bottom:3px}"
      "h3{font-size:1.05em}"
      "table{border-collapse:collapse;margin:10px 0 18px 0;font-size:0.92em}"
      "caption{text-align:left;font-weight:bold;padding:4px 0}"
      "th,td{border:1px solid #d0d0d0;padding:4px 9px;text-align:left;vertical-align:top}"
      "th{background:#f0f3f7}tr:nth-child(even) td{background:#fafafa}"
      "td.num,th.num{text-align:right;font-variant-numeric:tabular-nums}"
      "pre{background:#f6f6f6;border:1px solid #e0e0e0;padding:10px;overflow-x:auto;font-size:0.85em}"
      "figure{margin:16px 0 28px 0}img{max-width:100%;height:auto;border:1px solid #e0e0e0}"
      "figcaption{font-size:0.9em;color:#555;margin-top:4px}"
      ".good{color:#2ca02c}.bad{color:#d62728}"
      "@media print{figure{page-break-inside:avoid}}";
  return "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n"
         "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n<title>" +
         HtmlEscape(title_) + "</title>\n<style>" + kCss + "</style>\n</head>\n<body>\n<h1>" + HtmlEscape(title_) +
         "</h1>\n" + body_ + "</body>\n</html>\n";
}

void HtmlDocument::Write(const std::string& path) const { io::WriteFileAtomic(path, Render()); }

}  // namespace libfit::plot
