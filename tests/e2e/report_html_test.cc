// End-to-end: `evalharness import` (atomic, line-numbered errors) and `report --format html`
// opened in headless Chromium — every figure must decode, the screenshot must not be blank and
// the page must log nothing to the console.
#include <cairo.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "cli_fixture.h"

namespace {

using nlohmann::json;
namespace fs = std::filesystem;

constexpr auto kTimeout = std::chrono::seconds(90);

std::string Slurp(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  std::ostringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

bool Contains(const std::string& hay, const std::string& needle) {
  return hay.find(needle) != std::string::npos;
}

std::string FindChromium() {
  for (const char* p : {"/usr/bin/chromium", "/usr/bin/chromium-browser"}) {
    if (access(p, X_OK) == 0) return p;
  }
  return "";
}

std::string Row(const std::string& agent, const std::string& task, int seed, int score,
                const std::string& distractor, const std::string& family) {
  return agent + "," + task + "," + std::to_string(seed) + "," + std::to_string(score) +
         ",500000," + distractor + "," + family + "\n";
}

// Published-style rows: "pub-curl" (Contrastive) wins C8, "pub-sac" (Baseline-v0) wins C4.
std::string GoodCsv() {
  const std::vector<std::string> tasks = {"dmc/cartpole-swingup", "dmc/cheetah-run",
                                          "dmc/walker-walk",      "dmc/reacher-easy",
                                          "dmc/finger-spin",      "dmc/hopper-hop"};
  std::string csv = "agent,task,seed,score,steps,distractor,family\n";
  for (int seed = 0; seed < 5; ++seed) {
    for (size_t t = 0; t < tasks.size(); ++t) {
      const int d = 13 * seed + 29 * static_cast<int>(t);
      if (tasks[t] != "dmc/hopper-hop") {  // C8 has no hopper
        csv += Row("pub-curl", tasks[t], seed, 650 + d, "none", "Contrastive");
        csv += Row("pub-sac", tasks[t], seed, 420 + d, "none", "Baseline-v0");
      }
      csv += Row("pub-curl", tasks[t], seed, 250 + d, "natural-video", "Contrastive");
      csv += Row("pub-sac", tasks[t], seed, 380 + d, "natural-video", "Baseline-v0");
    }
  }
  return csv;
}

struct SurfaceDeleter {
  void operator()(cairo_surface_t* s) const { cairo_surface_destroy(s); }
};

// Fraction of pixels that are not (near) white, and the number of distinct colours seen.
std::pair<double, size_t> InkAndColours(const std::string& png) {
  std::unique_ptr<cairo_surface_t, SurfaceDeleter> s(
      cairo_image_surface_create_from_png(png.c_str()));
  if (cairo_surface_status(s.get()) != CAIRO_STATUS_SUCCESS) return {0.0, 0};
  const int w = cairo_image_surface_get_width(s.get()), h = cairo_image_surface_get_height(s.get());
  const int stride = cairo_image_surface_get_stride(s.get());
  const unsigned char* data = cairo_image_surface_get_data(s.get());
  size_t ink = 0;
  std::set<uint32_t> colours;
  for (int y = 0; y < h; ++y) {
    const auto* row = reinterpret_cast<const uint32_t*>(data + y * stride);
    for (int x = 0; x < w; ++x) {
      const uint32_t p = row[x] & 0xffffff;
      const int r = (p >> 16) & 255, g = (p >> 8) & 255, b = p & 255;
      if (r < 240 || g < 240 || b < 240) ++ink;
      if (colours.size() < 4096) colours.insert(p);
    }
  }
  return {static_cast<double>(ink) / (static_cast<double>(w) * h), colours.size()};
}

class ReportE2e : public e2e::CliFixture {
 protected:
  // In /tmp whatever $TMPDIR says, as Chromium reads the report from there.
  ReportE2e() : CliFixture("eh_report_e2e", kTimeout, false, "eh.db") {}

  std::string Write(const std::string& name, const std::string& text) {
    const std::string path = dir_ + "/" + name;
    std::ofstream(path) << text;
    return path;
  }
};

TEST_F(ReportE2e, ImportIsAtomicAndNamesBadLines) {
  const auto bad = Write("bad.csv",
                         "agent,task,seed,score\n"
                         "DER,ale/Pong,0,-19\n"
                         "DER,ale/Pongg,0,-19\n"
                         "DER,ale/Pong,1,n/a\n"
                         "DER,ale/Pong,0,-18\n");
  auto r = Eh({"--db", db_, "import", bad, "--source", "test table"});
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_TRUE(Contains(r.err, "line 3: unknown task 'ale/Pongg' (did you mean 'ale/Pong'?)"))
      << r.err;
  EXPECT_TRUE(Contains(r.err, "line 4: score 'n/a' is not a finite number")) << r.err;
  EXPECT_TRUE(Contains(r.err, "line 5: duplicate of line 2")) << r.err;
  auto count = Eh({"--db", db_, "query", "--format", "json", "SELECT COUNT(*) AS n FROM runs"});
  ASSERT_EQ(count.exit_code, 0) << count.err;
  EXPECT_EQ(json::parse(count.out)[0]["n"], 0) << "a bad file must import nothing";

  const auto good = Write("good.json", R"([{"agent": "DER", "task": "ale/Pong", "seed": 0,
  "score": -19.3, "steps": 100000, "family": "Baseline-v0"}])");
  auto ok = Eh({"--db", db_, "import", good, "--source", "test table"});
  ASSERT_EQ(ok.exit_code, 0) << ok.err;
  EXPECT_TRUE(Contains(ok.out, "imported 1 json row(s)")) << ok.out;
  EXPECT_TRUE(Contains(ok.out, "C3 (1)")) << ok.out;
  auto again = Eh({"--db", db_, "import", good, "--source", "test table"});
  EXPECT_EQ(again.exit_code, 2);
  EXPECT_TRUE(Contains(again.err, "already stored")) << again.err;
}

TEST_F(ReportE2e, HtmlReportRendersEveryFigureInChromium) {
  const auto csv = Write("published.csv", GoodCsv());
  auto imp = Eh({"--db", db_, "import", csv, "--source", "Example et al. 2021, Table 2"});
  ASSERT_EQ(imp.exit_code, 0) << imp.err;
  // One real run with two evaluation points, so a learning curve has a shape.
  auto run = Eh({"--db",
                 db_,
                 "run",
                 "--category",
                 "C8",
                 "--tasks",
                 "dmc/cartpole-swingup",
                 "--agents",
                 "random",
                 "--seeds",
                 "1",
                 "--steps",
                 "2000",
                 "--eval-every",
                 "1000",
                 "--eval-episodes",
                 "1",
                 "--render",
                 "fast",
                 "--workers",
                 "1"});
  ASSERT_EQ(run.exit_code, 0) << run.err;

  auto js = Eh({"--db", db_, "report", "--format", "json", "--reps", "2000", "--comparison-reps",
                "300", "--interval", "bca"});
  ASSERT_EQ(js.exit_code, 0) << js.err;
  const auto report = json::parse(js.out);
  ASSERT_EQ(report["categories"].size(), 2u) << report.dump(1);
  EXPECT_EQ(report["bootstrap"]["interval"], "bca");
  const auto& c8 = report["categories"][1];
  EXPECT_EQ(c8["id"], "C8");
  EXPECT_EQ(c8["suite"], "dmc");
  EXPECT_EQ(c8["ranking"]["order"][0]["agent"], "pub-curl");
  EXPECT_FALSE(c8["ranking"]["same_tasks"].get<bool>());  // random ran cartpole only
  EXPECT_EQ(report["categories"][0]["ranking"]["order"][0]["agent"], "pub-sac");
  EXPECT_TRUE(report["cross_category"]["winner_changes"].get<bool>());
  bool families_tau = false;
  for (const auto& k : report["cross_category"]["kendall"]) {
    if (k["level"] == "families") {
      families_tau = true;
      EXPECT_LT(k["kendall_tau"]["point"].get<double>(), 0.0);
    }
  }
  EXPECT_TRUE(families_tau);
  EXPECT_EQ(c8["agents"][0]["n_imported"], 25);
  // The bootstrap seed fixes every number: the same command prints the same report.
  auto again = Eh({"--db", db_, "report", "--format", "json", "--reps", "2000", "--comparison-reps",
                   "300", "--interval", "bca"});
  EXPECT_EQ(again.out, js.out);
  auto other = Eh({"--db", db_, "report", "--format", "json", "--reps", "2000", "--comparison-reps",
                   "300", "--interval", "bca", "--bootstrap-seed", "1"});
  EXPECT_NE(other.out, js.out);

  const std::string html = dir_ + "/report.html";
  auto rep = Eh({"--db", db_, "report", "--format", "html", "--out", html, "--reps", "2000",
                 "--comparison-reps", "300"});
  ASSERT_EQ(rep.exit_code, 0) << rep.err;
  const std::string page = Slurp(html);
  size_t figures = 0;
  for (size_t at = page.find("class=\"figure\""); at != std::string::npos;
       at = page.find("class=\"figure\"", at + 1)) {
    ++figures;
  }
  // The heat-map, 4 per cell, and one learning-curve figure per task of each cell.
  size_t cell_tasks = 0;
  for (const auto& cell : report["categories"]) {
    std::set<std::string> tasks;
    for (const auto& a : cell["agents"]) {
      for (const auto& t : a["tasks"]) tasks.insert(t["task"].get<std::string>());
    }
    cell_tasks += tasks.size();
  }
  EXPECT_GT(cell_tasks, 2u);
  EXPECT_EQ(figures, 1u + 2u * 4u + cell_tasks);
  EXPECT_FALSE(Contains(page, "src=\"http"));

  const std::string chromium = FindChromium();
  if (chromium.empty()) {
    GTEST_SKIP() << "chromium is not installed (Debian package `chromium`); the HTML report was "
                    "written and checked structurally but not rendered";
  }
  const std::vector<std::string> common = {"--headless",
                                           "--disable-gpu",
                                           "--no-sandbox",
                                           "--disable-dev-shm-usage",
                                           "--no-first-run",
                                           "--hide-scrollbars",
                                           "--user-data-dir=" + dir_ + "/profile",
                                           "--enable-logging=stderr",
                                           "--v=0"};
  // 1. The report as written: a screenshot, and nothing on the console.
  auto shot_args = common;
  shot_args.insert(shot_args.end(), {"--window-size=1280,4000",
                                     "--screenshot=" + dir_ + "/shot.png", "file://" + html});
  auto shot = e2e::RunCommand(chromium, shot_args, dir_, kTimeout);
  ASSERT_EQ(shot.exit_code, 0) << shot.err;
  EXPECT_FALSE(Contains(shot.err, "CONSOLE")) << shot.err;
  const auto [ink, colours] = InkAndColours(dir_ + "/shot.png");
  EXPECT_GT(ink, 0.05) << "screenshot is (nearly) blank";
  EXPECT_GT(colours, 50u) << "screenshot has too few colours to hold the plots";

  // 2. A copy with a checker appended (the report itself allows no scripts): after load it
  // writes how many figures decoded with a non-zero size into the DOM.
  std::string checked = page;
  const auto csp = checked.find("<meta http-equiv=\"Content-Security-Policy\"");
  ASSERT_NE(csp, std::string::npos);
  checked.erase(csp, checked.find('>', csp) + 1 - csp);
  checked.insert(
      checked.rfind("</body>"),
      "<script>window.addEventListener('load',()=>{const f=[...document.querySelectorAll("
      "'img.figure')];const ok=f.filter(i=>i.complete&&i.naturalWidth>0&&"
      "i.naturalHeight>0).length;const p=document.createElement('pre');p.id='figcheck';"
      "p.textContent='figures '+ok+'/'+f.length;document.body.appendChild(p);});"
      "</script>");
  const std::string checked_path = Write("checked.html", checked);
  auto dom_args = common;
  dom_args.insert(dom_args.end(),
                  {"--virtual-time-budget=5000", "--dump-dom", "file://" + checked_path});
  auto dom = e2e::RunCommand(chromium, dom_args, dir_, kTimeout);
  ASSERT_EQ(dom.exit_code, 0) << dom.err;
  const std::string want = "figures " + std::to_string(figures) + "/" + std::to_string(figures);
  EXPECT_TRUE(Contains(dom.out, want))
      << "not every figure rendered; DOM tail: "
      << dom.out.substr(dom.out.size() > 400 ? dom.out.size() - 400 : 0);
  EXPECT_FALSE(Contains(dom.err, "CONSOLE")) << dom.err;
}

}  // namespace
