// `evalharness render --task T --out sheet.png`: a contact sheet of what the agent sees; with
// --run N instead, one evaluation episode played by a trained learner (restored from the run's
// newest checkpoint) and, for a world model, what its model makes of it.
#include <fmt/format.h>
#include <fmt/ranges.h>

#include "categories/properties.h"
#include "harness/commands/commands.h"
#include "harness/diagnostics/contact_sheet.h"
#include "harness/diagnostics/model_sheet.h"
#include "harness/exit_codes.h"

namespace eh::harness {
namespace {

class RenderCommand final : public Command {
 public:
  RenderCommand(CLI::App& app, const CommonOptions& common) : common_(common) {
    app_ = app.add_subcommand("render", "Write a contact sheet of a task's pixel observations");
    auto* task = app_->add_option("--task", req_.task, "Task to render");
    auto* run =
        app_->add_option("--run", run_,
                         "A learner's run (of --db): one evaluation episode its policy plays "
                         "from the run's newest checkpoint, and a world model's (dreamer, "
                         "tia) views of it")
            ->check(CLI::PositiveNumber);
    task->excludes(run);
    run->excludes(task);
    app_->add_option("--distractor", distractor_, "none | natural-video");
    app_->add_option("--centring", centring_, "centred | off-centre | zoomed-out");
    app_->add_option("--render", req_.env.render.name, "Render setting: dmc | fast");
    app_->add_option("--size", size_, "Frame size in pixels (square)")->check(CLI::Range(16, 1024));
    app_->add_option("--steps", req_.steps, "Agent steps to play (default: whole episode)")
        ->check(CLI::NonNegativeNumber);
    app_->add_option("--frames", req_.frames, "Frames on the sheet")->check(CLI::Range(1, 256));
    app_->add_option("--columns", req_.columns, "Frames per row")->check(CLI::Range(1, 64));
    app_->add_option("--seed", req_.seed, "Episode seed (initial state and random actions)");
    app_->add_option("--distractor-videos", req_.env.distractor.videos_dir,
                     "Folder of background clips for --distractor natural-video");
    app_->add_flag("--distractor-grayscale", req_.env.distractor.grayscale,
                   "Grey-scale background clips");
    app_->add_option("--out", out_, "PNG file to write")->required();
  }

  int Execute() override {
    if (run_ > 0) return ExecuteRun();
    if (req_.task.empty()) {
      return ReportError(Error{ErrorCode::kInvalidArgument, "render needs --task or --run"});
    }
    auto d = categories::ParseDistractor(distractor_);
    if (!d) return ReportError(d.error());
    auto c = categories::ParseCentring(centring_);
    if (!c) return ReportError(c.error());
    req_.env.pipeline.distractor = *d;
    req_.env.pipeline.centring = *c;
    req_.env.state = false;
    req_.env.render.width = req_.env.render.height = size_;
    auto tasks = suites::TaskCatalogue::Load(common_.tasks_file);
    if (!tasks) return ReportError(tasks.error());
    auto sheet = RenderContactSheet(req_, *tasks);
    if (!sheet) return ReportError(sheet.error());
    if (auto st = WritePng(*sheet, out_); !st) return ReportError(st.error());
    fmt::print("wrote {} ({}x{}, {} frames of {})\n", out_, sheet->width, sheet->height,
               req_.frames, req_.task);
    return kExitOk;
  }

 private:
  // The run's own task and pipeline: --task's options do not apply.
  int ExecuteRun() {
    ModelSheetRequest r;
    r.db_path = common_.db_path;
    r.run_id = run_;
    r.seed = req_.seed;
    r.steps = req_.steps;
    r.frames = req_.frames;
    auto sheet = RenderModelSheet(r);
    if (!sheet) return ReportError(sheet.error());
    if (auto st = WritePng(sheet->image, out_); !st) return ReportError(st.error());
    fmt::print(
        "wrote {} ({}x{}): run {} at {} training steps, return {:.1f} over {} agent steps; "
        "rows: {}\n",
        out_, sheet->image.width, sheet->image.height, run_, sheet->env_steps,
        sheet->episode_return, sheet->agent_steps, fmt::join(sheet->rows, ", "));
    return kExitOk;
  }

  ContactSheetRequest req_;
  int64_t run_ = 0;
  std::string distractor_ = "none";
  const CommonOptions& common_;
  std::string centring_ = "centred";
  int size_ = 84;
  std::string out_;
};

}  // namespace

std::unique_ptr<Command> MakeRenderCommand(CLI::App& app, const CommonOptions& common) {
  return std::make_unique<RenderCommand>(app, common);
}

}  // namespace eh::harness
