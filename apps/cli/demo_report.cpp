#include "demo_report.h"

#include <sstream>
#include <vector>

#include "spa/core/error.h"
#include "spa/core/fs.h"
#include "spa/core/log.h"

namespace spa::cli {
namespace {

std::string escape(const std::string& s) {
  std::string o;
  for (char c : s) {
    switch (c) {
      case '&': o += "&amp;"; break;
      case '<': o += "&lt;"; break;
      case '>': o += "&gt;"; break;
      case '"': o += "&quot;"; break;
      default: o += c;
    }
  }
  return o;
}

// `code` and **bold** spans of one line of text (escaped first, so the markers survive).
std::string inline_html(const std::string& text) {
  const std::string s = escape(text);
  std::string o;
  bool code = false, bold = false;
  for (size_t i = 0; i < s.size(); ++i) {
    if (s[i] == '`') {
      o += code ? "</code>" : "<code>";
      code = !code;
    } else if (!code && s.compare(i, 2, "**") == 0) {
      o += bold ? "</b>" : "<b>";
      bold = !bold;
      ++i;
    } else {
      o += s[i];
    }
  }
  if (code) o += "</code>";
  if (bold) o += "</b>";
  return o;
}

std::vector<std::string> table_cells(const std::string& line) {
  std::vector<std::string> cells;
  std::string cell;
  for (size_t i = 1; i < line.size(); ++i) {  // line[0] is the leading '|'
    if (line[i] == '|') {
      cells.push_back(cell);
      cell.clear();
    } else {
      cell += line[i];
    }
  }
  for (auto& c : cells) {
    const size_t a = c.find_first_not_of(' '), b = c.find_last_not_of(' ');
    c = a == std::string::npos ? "" : c.substr(a, b - a + 1);
  }
  return cells;
}

bool is_separator_row(const std::string& line) { return line.find_first_not_of("|-: ") == std::string::npos; }

// One report section: its Markdown and, optionally, a .glb (relative to the report) to embed.
struct Section {
  std::string markdown;
  std::string glb;
};

// Image lines whose file is missing (a step that was skipped or failed) become a note, so that
// the page never asks for a file that is not there.
std::string drop_missing_images(const std::string& markdown, const fs::path& out) {
  std::istringstream in(markdown);
  std::string o, line;
  while (std::getline(in, line)) {
    const size_t mid = line.find("](");
    std::error_code ec;
    if (line.rfind("![", 0) == 0 && mid != std::string::npos && line.back() == ')' &&
        !fs::exists(out / line.substr(mid + 2, line.size() - mid - 3), ec))
      line = "(not produced: `" + line.substr(mid + 2, line.size() - mid - 3) + "`)";
    o += line + "\n";
  }
  return o;
}

std::string read_or(const fs::path& p, const std::string& fallback) {
  std::error_code ec;
  return fs::exists(p, ec) ? read_file_text(p) : fallback;
}

}  // namespace

std::string markdown_to_html(const std::string& markdown) {
  std::istringstream in(markdown);
  std::string html, line, paragraph;
  bool in_table = false, header_row = false;
  auto flush_paragraph = [&] {
    if (!paragraph.empty()) html += "<p>" + inline_html(paragraph) + "</p>\n";
    paragraph.clear();
  };
  auto close_table = [&] {
    if (in_table) html += "</table>\n";
    in_table = false;
  };
  while (std::getline(in, line)) {
    if (!line.empty() && line[0] == '|') {
      flush_paragraph();
      if (!in_table) {
        html += "<table>\n";
        in_table = header_row = true;
      }
      if (is_separator_row(line)) continue;
      const char* tag = header_row ? "th" : "td";
      html += "<tr>";
      for (const auto& c : table_cells(line)) html += fmt::format("<{0}>{1}</{0}>", tag, inline_html(c));
      html += "</tr>\n";
      header_row = false;
      continue;
    }
    close_table();
    if (line.empty()) {
      flush_paragraph();
    } else if (line[0] == '#') {
      flush_paragraph();
      const size_t level = std::min<size_t>(line.find_first_not_of('#'), 6);
      html += fmt::format("<h{0}>{1}</h{0}>\n", level, inline_html(line.substr(std::min(line.size(), level + 1))));
    } else if (line.rfind("![", 0) == 0 && line.find("](") != std::string::npos && line.back() == ')') {
      flush_paragraph();
      const size_t mid = line.find("](");
      html += fmt::format("<p><img alt=\"{}\" src=\"{}\"></p>\n", escape(line.substr(2, mid - 2)),
                          escape(line.substr(mid + 2, line.size() - mid - 3)));
    } else {
      paragraph += (paragraph.empty() ? "" : " ") + line;
    }
  }
  close_table();
  flush_paragraph();
  return html;
}

int write_demo_report(const fs::path& out, const std::string& produced_by, const fs::path& web_dist) {
  std::vector<Section> sections = {
      {"# spa demo report\n\nProduced by `" + produced_by +
       "`: the synthetic SMPL-X-format body model, two synthetic clothed subjects in the X-Humans layout, an avatar "
       "trained on each, animated with poses of a test take it never saw, a virtual try-on, and the evaluation "
       "against the test scans.\n",
       ""},
      {"## The subject (first training scan)\n\n![subject](renders/subject.png)\n", ""},
      {"## The avatar's points by semantic part\n\n![parts](renders/avatar_labels.png)\n", ""},
      {"## Animation of a test take (meshed by the spectral Poisson mesher)\n\n"
       "![animation](animation/alice/contact_sheet.png)\n\n"
       "Prediction beside the test scan of the same frame:\n\n![compare](renders/compare.png)\n\n"
       "Rigged glTF of the avatar with this take as its animation clip: `animation/alice/avatar.glb` (plays in any "
       "glTF viewer; `spa view animation/alice/avatar.glb` opens spa's).\n",
       "animation/alice/avatar.glb"},
      {"## Virtual try-on: alice wearing bob's clothes (body, arms, legs from bob)\n\n"
       "![try-on](animation/alice_wearing_bob/contact_sheet.png)\n\n"
       "Rigged glTF of the composed avatar: `animation/alice_wearing_bob/avatar.glb`.\n",
       "animation/alice_wearing_bob/avatar.glb"},
      {"## Training (alice)\n\n![loss](avatars/alice/loss_curve.png)\n", ""},
      {"## Evaluation on the test split (alice)\n\n" + read_or(out / "eval/alice/metrics.md", "(no metrics)\n"), ""},
  };

  for (auto& s : sections) s.markdown = drop_missing_images(s.markdown, out);
  std::string md;
  for (const auto& s : sections) md += s.markdown + "\n";
  write_text_atomic(out / "report.md", md);

  // The viewer travels with the report (a copy of web/dist), so the folder can be moved as is.
  std::error_code ec;
  const bool viewer = fs::is_regular_file(web_dist / "index.html", ec);
  if (viewer) {
    const fs::path tmp = out / "viewer.tmp";
    fs::remove_all(tmp, ec);
    fs::copy(web_dist, tmp, fs::copy_options::recursive);
    fs::remove_all(out / "viewer", ec);
    fs::rename(tmp, out / "viewer");
  } else {
    log::warn("demo report: the web viewer is not built ('{}' has no index.html); report.html shows no viewer "
              "(scripts/setup.sh --web builds it)",
              web_dist.string());
  }
  std::string html =
      "<!doctype html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>spa demo report</title>\n"
      "<link rel=\"icon\" href=\"data:,\">\n<style>\n"
      "body { font: 15px sans-serif; max-width: 1200px; margin: 2em auto; padding: 0 1em; color: #222; }\n"
      "img { max-width: 100%; } code { background: #f0f0f0; padding: 0 3px; }\n"
      "table { border-collapse: collapse; font-size: 13px; } th, td { border: 1px solid #ccc; padding: 3px 6px; }\n"
      "td { text-align: right; } td:first-child { text-align: left; }\n"
      "iframe.viewer { width: 100%; height: 560px; border: 1px solid #ccc; }\n"
      "</style>\n</head>\n<body>\n";
  int embedded = 0;
  for (const auto& s : sections) {
    html += markdown_to_html(s.markdown);
    if (s.glb.empty() || !fs::is_regular_file(out / s.glb, ec)) continue;
    if (viewer) {
      html += fmt::format("<iframe class=\"viewer\" title=\"{0}\" src=\"viewer/index.html?a=../{0}\"></iframe>\n",
                          escape(s.glb));
      ++embedded;
    } else {
      html += "<p>(The interactive viewer is not built: run <code>scripts/setup.sh --web</code>, then "
              "<code>spa demo</code> again.)</p>\n";
    }
  }
  html += "</body>\n</html>\n";
  write_text_atomic(out / "report.html", html);
  return embedded;
}

}  // namespace spa::cli
