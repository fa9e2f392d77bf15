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

void HtmlDocument::BeginSection(const std::string& id, const std::string& heading) {
  body_ += "<section id=\"" + HtmlEscape(id) + "\">\n";
  ++open_sections_;
  if (!heading.empty()) Heading(heading, 2);
}

void HtmlDocument::EndSection() {
  if (open_sections_ == 0) return;
  --open_sections_;
  body_ += "</section>\n";
}

void HtmlDocument::Paragraph(const std::string& text) { body_ += "<p>" + HtmlEscape(text) + "</p>\n"; }

void HtmlDocument::Preformatted(const std::string& text) { body_ += "<pre>" + HtmlEscape(text) + "</pre>\n"; }

void HtmlDocument::Table(const std::vector<std::string>& header, const std::vector<std::vector<std::string>>& rows,
                         const std::string& caption, const std::vector<bool>& numeric) {
  auto cls = [&](std::size_t c) { return c < numeric.size() && numeric[c] ? " class=\"num\"" : ""; };
  body_ += "<div class=\"table-wrap\"><table>\n";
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
  body_ += "</tbody></table></div>\n";
}

void HtmlDocument::ImagePng(std::span<const unsigned char> png, const std::string& alt, const std::string& caption) {
  ImagePngHtml(png, alt, HtmlEscape(caption));
}

void HtmlDocument::ImagePngHtml(std::span<const unsigned char> png, const std::string& alt, const std::string& caption_html) {
  body_ += "<figure><img alt=\"" + HtmlEscape(alt) + "\" src=\"data:image/png;base64," + Base64(png) + "\">";
  if (!caption_html.empty()) body_ += "<figcaption>" + caption_html + "</figcaption>";
  body_ += "</figure>\n";
}

void HtmlDocument::Raw(const std::string& html) { body_ += html; }

std::string HtmlDocument::Render() const {
  // One look with the PNGs: same greys, the series blue and orange. Tables
  // never widen the page: each scrolls in its own box (.table-wrap).
  static constexpr const char* kCss =
      "*{box-sizing:border-box}"
      "body{font-family:'DejaVu Sans',Helvetica,Arial,sans-serif;color:#232323;max-width:1200px;margin:0 auto;"
      "padding:8px 20px 24px 20px;line-height:1.4;font-size:15px}"
      "h1{font-size:1.45em;border-bottom:2px solid #1f77b4;padding-bottom:4px;margin:8px 0 6px 0}"
      "h2{font-size:1.2em;margin:1.6em 0 0.5em 0;border-bottom:1px solid #ddd;padding-bottom:3px}"
      "h3{font-size:1.02em;margin:1.1em 0 0.4em 0}"
      "p{margin:0.4em 0}"
      ".table-wrap{max-width:100%;overflow-x:auto;margin:8px 0 16px 0}"
      "table{border-collapse:collapse;font-size:0.92em}"
      "caption,.caption{text-align:left;font-weight:bold;padding:4px 0}.caption{margin-top:8px}"
      "th,td{border:1px solid #d0d0d0;padding:3px 8px;text-align:left;vertical-align:top}td{overflow-wrap:anywhere}"
      "th{background:#f0f3f7}tr:nth-child(even) td{background:#fafafa}"
      "td.num,th.num{text-align:right;font-variant-numeric:tabular-nums;white-space:nowrap}"
      "tr.chosen td{background:#e8f3e8;font-weight:bold}"
      "pre{background:#f6f6f6;border:1px solid #e0e0e0;padding:10px;overflow-x:auto;font-size:0.8em}"
      "figure{margin:10px 0 26px 0}img{display:block;max-width:100%;height:auto;border:1px solid #e0e0e0}"
      "figcaption{font-size:0.92em;margin-top:4px}figcaption .what{color:#555;display:block}"
      ".meta{color:#555;font-size:0.9em;margin:0 0 8px 0;overflow-wrap:anywhere}"
      ".verdict{border-left:8px solid #888;background:#f4f4f4;padding:8px 14px;margin:8px 0}"
      ".verdict.explained{border-color:#2ca02c;background:#eef7ee}"
      ".verdict.unexplained{border-color:#d62728;background:#fbeeee}"
      ".verdict .status{font-size:1.25em;font-weight:bold}"
      ".figures{display:flex;flex-wrap:wrap;gap:10px;margin:8px 0}"
      ".figure-card{flex:1 1 240px;border:1px solid #d0d0d0;border-radius:4px;padding:6px 12px}"
      ".figure-card .label{color:#555;font-size:0.88em}"
      ".figure-card .value{font-size:1.35em;font-weight:bold;font-variant-numeric:tabular-nums}"
      ".figure-card .sub{color:#555;font-size:0.85em}"
      "ul.effects{margin:4px 0;padding-left:22px}ul.effects li{margin:3px 0}"
      ".tag{display:inline-block;font-size:0.8em;padding:0 6px;border-radius:3px;border:1px solid #999}"
      ".tag.comp{border-color:#2ca02c;color:#1b6e1b}.tag.nuis{border-color:#ff7f0e;color:#a34f00}"
      ".next-step{border:1px solid #1f77b4;background:#eef4fa;padding:6px 14px;margin:10px 0}"
      ".flow{display:flex;flex-wrap:wrap;align-items:stretch;gap:6px;margin:8px 0;padding:0;list-style:none}"
      ".flow li{border:1px solid #d0d0d0;border-radius:4px;padding:4px 10px;min-width:120px}"
      ".flow li.stage .value{font-size:1.2em;font-weight:bold;font-variant-numeric:tabular-nums}"
      ".flow li.drop{border-style:dashed;color:#555;font-size:0.88em;max-width:260px}"
      ".good{color:#2ca02c}.bad{color:#d62728}"
      "@media print{"
      "@page{margin:14mm}"
      "body{max-width:none;font-size:11pt;padding:0}"
      "section{break-before:page}section#summary{break-before:auto}"
      "h2,h3{break-after:avoid}figure,tr,.figure-card,.verdict,.next-step{break-inside:avoid}"
      "img{max-height:240mm;width:auto}"
      ".table-wrap,pre{overflow:visible}pre{white-space:pre-wrap}"
      "}";
  return "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n"
         "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n<title>" +
         HtmlEscape(title_) + "</title>\n<style>" + kCss + "</style>\n</head>\n<body>\n<h1>" + HtmlEscape(title_) +
         "</h1>\n" + body_ + "</body>\n</html>\n";
}

void HtmlDocument::Write(const std::string& path) const { io::WriteFileAtomic(path, Render()); }

}  // namespace libfit::plot
