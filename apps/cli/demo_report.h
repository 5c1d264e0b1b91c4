// spa demo's one-page report, from what the demo's steps left in its folder: report.md, and
// report.html with the same text, pictures and metric table plus the web viewer embedded on the
// animated avatar and on the try-on (issue #18). The page loads .glb files, which browsers refuse
// from file:// pages, so it is opened through `spa view demo_out/report.html`.
#pragma once
#include <filesystem>
#include <string>

namespace spa::cli {

// The Markdown subset the report uses, as HTML: '#' headings, paragraphs, image lines
// (![alt](src)), pipe tables (the first row is the header), `code` and **bold**; text is escaped.
std::string markdown_to_html(const std::string& markdown);

// Writes out/report.md and out/report.html (each atomically). When web_dist/index.html exists
// (the built viewer, scripts/setup.sh --web), copies web_dist to out/viewer and embeds it on each
// .glb the report names that exists (iframe class "viewer"); otherwise the page says how to build
// it. Returns the number of embedded viewers.
int write_demo_report(const std::filesystem::path& out, const std::string& produced_by,
                      const std::filesystem::path& web_dist);

}  // namespace spa::cli
