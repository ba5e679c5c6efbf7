#include "reports/plots.h"

#include <cairo-svg.h>
#include <cairo.h>
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <set>

#include "common/fnv.h"

namespace eh::reports {
namespace {

struct SurfaceDeleter {
  void operator()(cairo_surface_t* s) const { cairo_surface_destroy(s); }
};
struct ContextDeleter {
  void operator()(cairo_t* c) const { cairo_destroy(c); }
};

struct Rgb {
  double r, g, b;
};

// One colour per agent across every plot and report, derived from its row label (FNV-1a over
// the label, into Tableau 20: distinguishable, colour-blind-tolerant), so "sac" is the same
// colour in every cell. Two labels may share a colour (20 of them): the legend still names both.
Rgb AgentColour(const std::string& label) {
  static const Rgb kPalette[] = {
      {0.122, 0.467, 0.706}, {0.682, 0.780, 0.910}, {1.000, 0.498, 0.055}, {1.000, 0.733, 0.471},
      {0.173, 0.627, 0.173}, {0.596, 0.875, 0.541}, {0.839, 0.153, 0.157}, {1.000, 0.596, 0.588},
      {0.580, 0.404, 0.741}, {0.773, 0.690, 0.835}, {0.549, 0.337, 0.294}, {0.769, 0.612, 0.580},
      {0.890, 0.467, 0.761}, {0.969, 0.714, 0.824}, {0.498, 0.498, 0.498}, {0.780, 0.780, 0.780},
      {0.737, 0.741, 0.133}, {0.859, 0.859, 0.553}, {0.090, 0.745, 0.812}, {0.620, 0.855, 0.898}};
  return kPalette[Fnv1a(label) % (sizeof(kPalette) / sizeof(kPalette[0]))];
}

// Diverging blue–white–red for values in [0, 1] (0.5 is white).
Rgb Diverging(double v) {
  v = std::clamp(v, 0.0, 1.0);
  const Rgb lo{0.230, 0.299, 0.754}, mid{0.95, 0.95, 0.95}, hi{0.706, 0.016, 0.150};
  const Rgb& a = v < 0.5 ? lo : mid;
  const Rgb& b = v < 0.5 ? mid : hi;
  const double t = v < 0.5 ? v / 0.5 : (v - 0.5) / 0.5;
  return {a.r + t * (b.r - a.r), a.g + t * (b.g - a.g), a.b + t * (b.b - a.b)};
}

// Sequential white-to-green for the family heat-map.
Rgb Sequential(double v) {
  v = std::clamp(v, 0.0, 1.0);
  return {1.0 - 0.85 * v, 1.0 - 0.45 * v, 1.0 - 0.75 * v};
}

cairo_status_t AppendToString(void* closure, const unsigned char* data, unsigned int length) {
  static_cast<std::string*>(closure)->append(reinterpret_cast<const char*>(data), length);
  return CAIRO_STATUS_SUCCESS;
}

// The width `s` takes in DejaVu Sans at `size` points, measured on a scratch surface, so a
// figure can be made wide enough for its title before its canvas exists.
double TextWidth(const std::string& s, double size, bool bold) {
  const std::unique_ptr<cairo_surface_t, SurfaceDeleter> scratch(
      cairo_image_surface_create(CAIRO_FORMAT_A8, 1, 1));
  const std::unique_ptr<cairo_t, ContextDeleter> cr(cairo_create(scratch.get()));
  cairo_select_font_face(cr.get(), "DejaVu Sans", CAIRO_FONT_SLANT_NORMAL,
                         bold ? CAIRO_FONT_WEIGHT_BOLD : CAIRO_FONT_WEIGHT_NORMAL);
  cairo_set_font_size(cr.get(), size);
  cairo_text_extents_t e;
  cairo_text_extents(cr.get(), s.c_str(), &e);
  return e.x_advance;
}

// An SVG surface writing into a string, with the cairo context that draws on it.
class SvgCanvas {
 public:
  SvgCanvas(double width, double height)
      : width_(width),
        height_(height),
        surface_(cairo_svg_surface_create_for_stream(AppendToString, &svg_, width, height)),
        cr_(cairo_create(surface_.get())) {
    cairo_set_source_rgb(cr_.get(), 1, 1, 1);
    cairo_paint(cr_.get());
    cairo_set_source_rgb(cr_.get(), 0.1, 0.1, 0.1);  // text drawn before any Colour() is dark
    cairo_select_font_face(cr_.get(), "DejaVu Sans", CAIRO_FONT_SLANT_NORMAL,
                           CAIRO_FONT_WEIGHT_NORMAL);
    cairo_set_font_size(cr_.get(), 11);
    cairo_set_line_width(cr_.get(), 1.0);
  }

  cairo_t* cr() const { return cr_.get(); }
  double width() const { return width_; }
  double height() const { return height_; }

  void Colour(const Rgb& c, double alpha = 1.0) {
    cairo_set_source_rgba(cr(), c.r, c.g, c.b, alpha);
  }

  // Text anchored at (x, y): align 0 = left, 0.5 = centred, 1 = right; baseline at y.
  void Text(const std::string& s, double x, double y, double align = 0.0, double size = 11,
            bool bold = false) {
    cairo_select_font_face(cr(), "DejaVu Sans", CAIRO_FONT_SLANT_NORMAL,
                           bold ? CAIRO_FONT_WEIGHT_BOLD : CAIRO_FONT_WEIGHT_NORMAL);
    cairo_set_font_size(cr(), size);
    cairo_text_extents_t e;
    cairo_text_extents(cr(), s.c_str(), &e);
    cairo_move_to(cr(), x - align * e.x_advance, y);
    cairo_show_text(cr(), s.c_str());
  }

  // Finishes the surface and returns the SVG document, or the cairo error.
  Result<std::string> Finish() {
    const cairo_status_t st = cairo_status(cr());
    cr_.reset();
    cairo_surface_finish(surface_.get());
    const cairo_status_t sst = cairo_surface_status(surface_.get());
    surface_.reset();
    if (st != CAIRO_STATUS_SUCCESS || sst != CAIRO_STATUS_SUCCESS) {
      return Fail(
          ErrorCode::kInternal,
          std::string("cairo: ") + cairo_status_to_string(st != CAIRO_STATUS_SUCCESS ? st : sst));
    }
    return svg_;
  }

 private:
  double width_, height_;
  std::string svg_;  // declared before the surface: the surface writes into it until finished
  std::unique_ptr<cairo_surface_t, SurfaceDeleter> surface_;
  std::unique_ptr<cairo_t, ContextDeleter> cr_;
};

// A plotting rectangle with data ranges and the mapping between them.
struct Axes {
  double x0, y0, w, h;            // pixel rectangle (y0 = top)
  double xmin, xmax, ymin, ymax;  // data ranges

  double X(double v) const { return x0 + (v - xmin) / (xmax - xmin) * w; }
  double Y(double v) const { return y0 + h - (v - ymin) / (ymax - ymin) * h; }
};

// "Nice" tick values covering [lo, hi] (1, 2, 5 × 10^k steps).
std::vector<double> Ticks(double lo, double hi, int target = 5) {
  const double span = hi - lo;
  if (!(span > 0)) return {lo};
  const double raw = span / target;
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  double step = mag;
  for (double m : {1.0, 2.0, 5.0, 10.0}) {
    step = m * mag;
    if (span / step <= target) break;
  }
  std::vector<double> out;
  for (double v = std::ceil(lo / step) * step; v <= hi + 1e-9 * span; v += step) {
    out.push_back(std::abs(v) < 1e-12 * span ? 0.0 : v);
  }
  return out;
}

std::string TickLabel(double v) {
  if (std::abs(v) >= 10000) return fmt::format("{:.0f}k", v / 1000);
  return fmt::format("{:g}", std::round(v * 1000) / 1000);
}

void DrawFrame(SvgCanvas& c, const Axes& a, bool x_ticks, bool y_ticks, const std::string& xlabel,
               const std::string& ylabel) {
  cairo_t* cr = c.cr();
  c.Colour({0.85, 0.85, 0.85});
  cairo_set_line_width(cr, 0.6);
  if (x_ticks) {
    for (double t : Ticks(a.xmin, a.xmax)) {
      cairo_move_to(cr, a.X(t), a.y0);
      cairo_line_to(cr, a.X(t), a.y0 + a.h);
    }
  }
  if (y_ticks) {
    for (double t : Ticks(a.ymin, a.ymax)) {
      cairo_move_to(cr, a.x0, a.Y(t));
      cairo_line_to(cr, a.x0 + a.w, a.Y(t));
    }
  }
  cairo_stroke(cr);
  c.Colour({0.2, 0.2, 0.2});
  cairo_set_line_width(cr, 1.0);
  cairo_rectangle(cr, a.x0, a.y0, a.w, a.h);
  cairo_stroke(cr);
  if (x_ticks) {
    for (double t : Ticks(a.xmin, a.xmax)) c.Text(TickLabel(t), a.X(t), a.y0 + a.h + 13, 0.5, 10);
  }
  if (y_ticks) {
    for (double t : Ticks(a.ymin, a.ymax)) c.Text(TickLabel(t), a.x0 - 4, a.Y(t) + 3.5, 1.0, 10);
  }
  if (!xlabel.empty()) c.Text(xlabel, a.x0 + a.w / 2, a.y0 + a.h + 28, 0.5, 11);
  if (!ylabel.empty()) {
    cairo_save(cr);
    cairo_translate(cr, a.x0 - 38, a.y0 + a.h / 2);
    cairo_rotate(cr, -M_PI / 2);
    c.Text(ylabel, 0, 0, 0.5, 11);
    cairo_restore(cr);
  }
}

// Fills the band path just built, lightly, and outlines it with a thin dashed line in the
// same colour: where bands of several agents overlap, each band's edges stay readable.
void FillBand(SvgCanvas& c, const Rgb& colour) {
  cairo_close_path(c.cr());
  c.Colour(colour, 0.15);
  cairo_fill_preserve(c.cr());
  c.Colour(colour, 0.7);
  const double dash[] = {3.0, 2.0};
  cairo_set_dash(c.cr(), dash, 2, 0);
  cairo_set_line_width(c.cr(), 0.8);
  cairo_stroke(c.cr());
  cairo_set_dash(c.cr(), nullptr, 0, 0);
}

void Legend(SvgCanvas& c, const std::vector<std::string>& names, double x, double y) {
  for (size_t i = 0; i < names.size(); ++i) {
    c.Colour(AgentColour(names[i]));
    cairo_rectangle(c.cr(), x, y + 16.0 * static_cast<double>(i) - 9, 12, 10);
    cairo_fill(c.cr());
    c.Colour({0.1, 0.1, 0.1});
    c.Text(names[i], x + 17, y + 16.0 * static_cast<double>(i), 0.0, 11);
  }
}

std::vector<const AgentRow*> Scored(const CategoryRow& cell) {
  std::vector<const AgentRow*> out;
  for (const auto& a : cell.agents) {
    if (a.n_runs > 0) out.push_back(&a);
  }
  return out;
}

// An interval's drawn extent: the point alone where there is no interval (nothing to resample).
double Lo(const Interval& i) { return i.has_ci ? i.lo : i.point; }
double Hi(const Interval& i) { return i.has_ci ? i.hi : i.point; }

std::string CellTitle(const CategoryRow& cell) { return cell.id + " (" + cell.suite + ")"; }

}  // namespace

Result<std::string> IntervalEstimatesSvg(const CategoryRow& cell) {
  const auto agents = Scored(cell);
  const double label_w = 130, panel_w = 170, gap = 18, row_h = 22, top = 40, bottom = 42;
  const double height =
      top + bottom + row_h * static_cast<double>(std::max<size_t>(agents.size(), 1));
  SvgCanvas c(label_w + 4 * (panel_w + gap) + 10, height);
  c.Text(CellTitle(cell) + ": aggregate normalised scores with 95% intervals", 10, 16, 0, 12, true);
  const char* titles[] = {"Mean", "Median", "IQM", "Optimality gap"};
  for (int k = 0; k < 4; ++k) {
    double lo = 0.0, hi = 1.0;
    for (const auto* a : agents) {
      lo = std::min(lo, Lo(a->metrics.at(k)));
      hi = std::max(hi, Hi(a->metrics.at(k)));
    }
    const double pad = 0.05 * (hi - lo);
    Axes ax{label_w + k * (panel_w + gap),
            top,
            panel_w,
            height - top - bottom,
            lo - pad,
            hi + pad,
            0,
            1};
    DrawFrame(c, ax, true, false, titles[k], "");
    for (size_t i = 0; i < agents.size(); ++i) {
      const Interval& iv = agents[i]->metrics.at(k);
      const double y = top + row_h * (static_cast<double>(i) + 0.5);
      if (iv.has_ci) {  // no bar where there is no interval: only the point is known
        c.Colour(AgentColour(agents[i]->agent), 0.35);
        cairo_rectangle(c.cr(), ax.X(iv.lo), y - 6, std::max(1.0, ax.X(iv.hi) - ax.X(iv.lo)), 12);
        cairo_fill(c.cr());
      }
      c.Colour(AgentColour(agents[i]->agent));
      cairo_set_line_width(c.cr(), 2.0);
      cairo_move_to(c.cr(), ax.X(iv.point), y - 7);
      cairo_line_to(c.cr(), ax.X(iv.point), y + 7);
      cairo_stroke(c.cr());
      if (k == 0) {
        c.Colour({0.1, 0.1, 0.1});
        c.Text(agents[i]->agent + (agents[i]->n_imported ? " *" : ""), label_w - 8, y + 4, 1.0);
      }
    }
  }
  return c.Finish();
}

Result<std::string> PerformanceProfilesSvg(const CategoryRow& cell) {
  const auto agents = Scored(cell);
  SvgCanvas c(620, 340);
  c.Text(CellTitle(cell) + ": performance profiles (fraction of runs with score > τ)", 10, 16, 0,
         12, true);
  const double tmax = cell.taus.empty() ? 1.0 : cell.taus.back();
  Axes ax{60, 34, 400, 256, 0, tmax, 0, 1};
  DrawFrame(c, ax, true, true, "normalised score τ", "fraction of runs > τ");
  for (const auto* a : agents) {
    const auto& p = a->profile;
    if (p.empty()) continue;
    const bool band =
        std::all_of(p.begin(), p.end(), [](const ProfilePoint& q) { return q.fraction.has_ci; });
    if (band) {
      cairo_move_to(c.cr(), ax.X(p[0].tau), ax.Y(p[0].fraction.hi));
      for (const auto& q : p) cairo_line_to(c.cr(), ax.X(q.tau), ax.Y(q.fraction.hi));
      for (auto it = p.rbegin(); it != p.rend(); ++it) {
        cairo_line_to(c.cr(), ax.X(it->tau), ax.Y(it->fraction.lo));
      }
      FillBand(c, AgentColour(a->agent));
    }
    c.Colour(AgentColour(a->agent));
    cairo_set_line_width(c.cr(), 2.0);
    cairo_move_to(c.cr(), ax.X(p[0].tau), ax.Y(p[0].fraction.point));
    for (const auto& q : p) cairo_line_to(c.cr(), ax.X(q.tau), ax.Y(q.fraction.point));
    cairo_stroke(c.cr());
  }
  std::vector<std::string> names;
  for (const auto* a : agents) names.push_back(a->agent);
  Legend(c, names, 475, 50);
  return c.Finish();
}

Result<std::string> ProbabilityMatrixSvg(const CategoryRow& cell) {
  std::vector<std::string> names;
  for (const auto& e : cell.ranking.entries) names.push_back(e.agent);
  const double label_w = 130, cell_w = 84, cell_h = 40, top = 60;
  const double n = static_cast<double>(std::max<size_t>(names.size(), 1));
  SvgCanvas c(label_w + cell_w * n + 20, top + cell_h * n + 30);
  c.Text(CellTitle(cell) + ": P(row > column) with 95% intervals", 10, 16, 0, 12, true);
  for (size_t j = 0; j < names.size(); ++j) {
    c.Colour({0.1, 0.1, 0.1});
    c.Text(names[j], label_w + cell_w * (static_cast<double>(j) + 0.5), top - 8, 0.5, 10);
  }
  for (size_t i = 0; i < names.size(); ++i) {
    const double y = top + cell_h * static_cast<double>(i);
    c.Colour({0.1, 0.1, 0.1});
    c.Text(names[i], label_w - 6, y + cell_h / 2 + 4, 1.0, 10);
    for (size_t j = 0; j < names.size(); ++j) {
      const double x = label_w + cell_w * static_cast<double>(j);
      const PairComparison* pc = nullptr;
      for (const auto& p : cell.comparisons) {
        if (p.x == names[i] && p.y == names[j]) pc = &p;
      }
      c.Colour(pc ? Diverging(pc->probability.point) : Rgb{0.88, 0.88, 0.88});
      cairo_rectangle(c.cr(), x, y, cell_w - 2, cell_h - 2);
      cairo_fill(c.cr());
      if (pc) {
        c.Colour({0.05, 0.05, 0.05});
        c.Text(fmt::format("{:.2f}", pc->probability.point), x + cell_w / 2, y + 17, 0.5, 11, true);
        c.Text(pc->probability.has_ci
                   ? fmt::format("[{:.2f}, {:.2f}]", pc->probability.lo, pc->probability.hi)
                   : std::string("[—]"),
               x + cell_w / 2, y + 31, 0.5, 9);
      }
    }
  }
  return c.Finish();
}

std::pair<int64_t, int64_t> CurveStepRange(const CategoryRow& cell) {
  // The axis fits the harness's runs: a published curve to 500k beside 50k runs would squash
  // them against 0. Imported points past the runs' last step are kept in the data, not drawn.
  int64_t run_max = 0, all_max = 1;
  for (const auto* a : Scored(cell)) {
    for (const auto& p : a->curve) {
      all_max = std::max(all_max, p.step);
      if (a->n_imported < a->n_runs) run_max = std::max(run_max, p.step);
    }
  }
  return {run_max > 0 ? run_max : all_max, all_max};
}

Result<std::string> LearningCurvesSvg(const CategoryRow& cell) {
  const auto agents = Scored(cell);
  const auto [smax_steps, all_steps] = CurveStepRange(cell);
  const double smax = static_cast<double>(smax_steps), all_max = static_cast<double>(all_steps);
  double ymax = 1.0, ymin = 0.0;
  std::vector<std::vector<CurvePoint>> curves;
  for (const auto* a : agents) {
    std::vector<CurvePoint> shown;
    for (const auto& p : a->curve) {
      if (static_cast<double>(p.step) > smax) continue;
      shown.push_back(p);
      ymax = std::max(ymax, Hi(p.iqm));
      ymin = std::min(ymin, Lo(p.iqm));
    }
    curves.push_back(std::move(shown));
  }
  SvgCanvas c(620, 340);
  c.Text(CellTitle(cell) + ": learning curves (IQM over runs × tasks, 95% intervals)", 10, 16, 0,
         12, true);
  if (all_max > smax) {
    c.Text(fmt::format("imported curves go on to {:.0f} env steps; the axis ends at the runs' "
                       "last evaluation",
                       all_max),
           60, 334, 0, 9);
  }
  Axes ax{60, 34, 400, 256, 0, smax, ymin, ymax};
  DrawFrame(c, ax, true, true, "training environment steps", "IQM normalised score");
  for (size_t i = 0; i < agents.size(); ++i) {
    const auto& p = curves[i];
    if (p.empty()) continue;
    const auto sx = [&](const CurvePoint& q) { return ax.X(static_cast<double>(q.step)); };
    const bool band =
        std::all_of(p.begin(), p.end(), [](const CurvePoint& q) { return q.iqm.has_ci; });
    if (p.size() > 1 && band) {
      cairo_move_to(c.cr(), sx(p[0]), ax.Y(p[0].iqm.hi));
      for (const auto& q : p) cairo_line_to(c.cr(), sx(q), ax.Y(q.iqm.hi));
      for (auto it = p.rbegin(); it != p.rend(); ++it)
        cairo_line_to(c.cr(), sx(*it), ax.Y(it->iqm.lo));
      FillBand(c, AgentColour(agents[i]->agent));
    }
    c.Colour(AgentColour(agents[i]->agent));
    cairo_set_line_width(c.cr(), 2.0);
    cairo_move_to(c.cr(), sx(p[0]), ax.Y(p[0].iqm.point));
    for (const auto& q : p) cairo_line_to(c.cr(), sx(q), ax.Y(q.iqm.point));
    cairo_stroke(c.cr());
    for (const auto& q : p) {
      cairo_arc(c.cr(), sx(q), ax.Y(q.iqm.point), 3, 0, 2 * M_PI);
      cairo_fill(c.cr());
    }
  }
  std::vector<std::string> names;
  for (const auto* a : agents) names.push_back(a->agent);
  Legend(c, names, 475, 50);
  return c.Finish();
}

Result<std::string> TaskCurvesSvg(const CategoryRow& cell, const std::string& task) {
  const auto agents = Scored(cell);
  const double smax = static_cast<double>(CurveStepRange(cell).first);
  double ymax = 1.0, ymin = 0.0;
  std::vector<std::vector<TaskScores::CurveStep>> curves;
  std::vector<std::string> names;
  for (const auto* a : agents) {
    std::vector<TaskScores::CurveStep> shown;
    for (const auto& t : a->tasks) {
      if (t.task != task) continue;
      for (const auto& p : t.curve) {
        if (static_cast<double>(p.step) > smax) continue;
        shown.push_back(p);
        ymax = std::max(ymax, p.mean);
        ymin = std::min(ymin, p.mean);
      }
    }
    curves.push_back(std::move(shown));
    names.push_back(a->agent);
  }
  SvgCanvas c(620, 340);
  c.Text(CellTitle(cell) + ", " + task + ": learning curves (mean score over the task's runs)", 10,
         16, 0, 12, true);
  Axes ax{60, 34, 400, 256, 0, smax, ymin, ymax};
  DrawFrame(c, ax, true, true, "training environment steps", "mean normalised score");
  for (size_t i = 0; i < agents.size(); ++i) {
    const auto& p = curves[i];
    if (p.empty()) continue;
    const auto sx = [&](const TaskScores::CurveStep& q) {
      return ax.X(static_cast<double>(q.step));
    };
    c.Colour(AgentColour(agents[i]->agent));
    cairo_set_line_width(c.cr(), 2.0);
    cairo_move_to(c.cr(), sx(p[0]), ax.Y(p[0].mean));
    for (const auto& q : p) cairo_line_to(c.cr(), sx(q), ax.Y(q.mean));
    cairo_stroke(c.cr());
    for (const auto& q : p) {
      cairo_arc(c.cr(), sx(q), ax.Y(q.mean), 3, 0, 2 * M_PI);
      cairo_fill(c.cr());
    }
  }
  Legend(c, names, 475, 50);
  return c.Finish();
}

Result<std::string> FamilyHeatmapSvg(const Report& report) {
  std::set<std::string> family_set;
  for (const auto& c : report.categories) {
    for (const auto& f : c.families) family_set.insert(f.family);
  }
  const std::vector<std::string> families(family_set.begin(), family_set.end());
  const double label_w = 90, cell_w = 120, cell_h = 40, top = 62;
  const double nf = static_cast<double>(std::max<size_t>(families.size(), 1));
  const double nc = static_cast<double>(std::max<size_t>(report.categories.size(), 1));
  // The title is wider than the grid of one or two families: the figure fits whichever is wider.
  const std::string title = "Method families: best algorithm's IQM per cell (bold = cell winner)";
  SvgCanvas c(std::max(label_w + cell_w * nf + 20, TextWidth(title, 12, true) + 20),
              top + cell_h * nc + 20);
  c.Text(title, 10, 16, 0, 12, true);
  double vmax = 1.0;
  for (const auto& cat : report.categories) {
    for (const auto& f : cat.families) vmax = std::max(vmax, f.iqm.point);
  }
  for (size_t j = 0; j < families.size(); ++j) {
    c.Colour({0.1, 0.1, 0.1});
    c.Text(families[j], label_w + cell_w * (static_cast<double>(j) + 0.5), top - 8, 0.5, 10);
  }
  for (size_t i = 0; i < report.categories.size(); ++i) {
    const auto& cat = report.categories[i];
    const double y = top + cell_h * static_cast<double>(i);
    c.Colour({0.1, 0.1, 0.1});
    c.Text(cat.Key(), label_w - 6, y + cell_h / 2 + 4, 1.0, 10);
    for (size_t j = 0; j < families.size(); ++j) {
      const double x = label_w + cell_w * static_cast<double>(j);
      const FamilyBest* fb = nullptr;
      for (const auto& f : cat.families) {
        if (f.family == families[j]) fb = &f;
      }
      c.Colour(fb ? Sequential(fb->iqm.point / vmax) : Rgb{0.9, 0.9, 0.9});
      cairo_rectangle(c.cr(), x, y, cell_w - 2, cell_h - 2);
      cairo_fill(c.cr());
      if (fb) {
        const bool winner = !cat.families.empty() && cat.families.data() == fb;
        c.Colour({0.05, 0.05, 0.05});
        c.Text(fmt::format("{:.3f}", fb->iqm.point), x + cell_w / 2, y + 17, 0.5, 11, winner);
        c.Text(fb->agent, x + cell_w / 2, y + 31, 0.5, 9);
      }
    }
  }
  return c.Finish();
}

}  // namespace eh::reports
