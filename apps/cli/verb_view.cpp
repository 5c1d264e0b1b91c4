// spa view: serves the web viewer (web/dist, built by `npm run build` in web/) and one or two
// .glb files on 127.0.0.1, and prints the URL to open. Given an .html page instead (the demo's
// report.html, which embeds a copy of the viewer), it serves that page's folder. What it serves
// and refuses: static_server.h, docs/SECURITY.md.
#include <csignal>
#include <cstdio>
#include <cstdlib>

#include "spa/cli/cli_util.h"
#include "spa/cli/verbs.h"
#include "spa/core/error.h"
#include "spa/core/fs.h"
#include "static_server.h"

namespace spa::cli {
namespace {
volatile std::sig_atomic_t g_stop = 0;
void on_signal(int) { g_stop = 1; }
}  // namespace

int verb_view(const Args& args) {
  CLI::App app{"Serve the web viewer on 127.0.0.1 for one .glb (or two side by side), or a page that embeds it "
               "(spa demo's report.html), and print the URL; Ctrl-C stops it.",
               "spa view"};
  std::vector<fs::path> files;
  fs::path web = default_web_dir();
  ServeOptions serve;
  app.add_option("FILE", files,
                 "One or two .glb files (spa animate --export glb / glb-baked), or an .html page to serve with its "
                 "folder (spa demo's report.html)")
      ->required()
      ->expected(1, 2);
  app.add_option("--port", serve.port, "Port (0: any free port)")->capture_default_str();
  app.add_option("--host", serve.host,
                 "Address to listen on. Only 127.0.0.1 by default: any other lets other machines (or, for 0.0.0.0, "
                 "every network this one is on) read the served files; spa prints a warning")
      ->capture_default_str();
  app.add_option("--web", web, "The built viewer folder (default: $SPA_WEB_DIR, else web/dist of the source tree)");
  CommonOptions common;
  add_common_options(app, common);
  if (auto rc = parse_args(app, args)) return *rc;
  apply_common_options(common);
  if (serve.host != "127.0.0.1" && serve.host != "localhost" && serve.host != "::1")
    std::fprintf(stderr,
                 "spa view: warning: listening on %s, not on 127.0.0.1: anyone who can reach this address can read "
                 "the served files (no password, no encryption)\n",
                 serve.host.c_str());
  const std::string shown_host = serve.host.find(':') != std::string::npos ? "[" + serve.host + "]" : serve.host;
  const auto serve_until_signal = [](StaticServer& server, const std::string& url) {
    std::printf("spa view: %s\n", url.c_str());
    std::fflush(stdout);
    std::signal(SIGINT, on_signal);
    std::signal(SIGTERM, on_signal);
    server.serve([] { return g_stop != 0; });
    return 0;
  };
  if (files.size() == 1 && files[0].extension() == ".html") {
    std::error_code ec;
    SPA_CHECK(fs::is_regular_file(files[0], ec), "'{}' is not a file", files[0].string());
    const fs::path root = fs::absolute(files[0]).parent_path();
    StaticServer server(root, {}, serve);
    return serve_until_signal(server, fmt::format("http://{}:{}/{}", shown_host, server.port(),
                                                  files[0].filename().string()));
  }
  for (const auto& f : files) {
    std::error_code ec;
    SPA_CHECK(fs::is_regular_file(f, ec), "'{}' is not a file", f.string());
    SPA_CHECK(f.extension() == ".glb", "'{}': expected a .glb file (or one .html page), got extension '{}'", f.string(),
              f.extension().string());
  }
  SPA_CHECK(fs::is_regular_file(web / "index.html"),
            "the viewer is not built: '{}' has no index.html (run scripts/setup.sh --web, or `npm ci && npm run build` "
            "in web/)",
            web.string());
  StaticServer server(web, files, serve);
  std::string url = fmt::format("http://{}:{}/?a={}", shown_host, server.port(), server.file_url(0));
  if (files.size() > 1) url += "&b=" + server.file_url(1);
  return serve_until_signal(server, url);
}

}  // namespace spa::cli
