// `evalharness model --task T [--centring C] [--facts] [--out FILE|-]`: the MJCF a task compiles,
// as MuJoCo saves it after the pipeline's camera change, or the compiled quantities as JSON.
#include "suites/mujoco/model.h"

#include <fmt/format.h>

#include "categories/properties.h"
#include "common/files.h"
#include "harness/commands/commands.h"
#include "harness/exit_codes.h"
#include "suites/external/task_registrations.h"
#include "suites/mujoco/model_facts.h"
#include "suites/registry.h"

namespace eh::harness {
namespace {

class ModelCommand final : public Command {
 public:
  ModelCommand(CLI::App& app, const CommonOptions& common) : common_(common) {
    app_ = app.add_subcommand(
        "model", "Write the MuJoCo model a control-suite task simulates (MJCF, or --facts JSON)");
    auto* task = app_->add_option("--task", task_, "Task whose model to write");
    auto* file = app_->add_option(
        "--file", file_, "An MJCF file to compile instead (e.g. dm_control's, to compare)");
    task->excludes(file);
    app_->add_option("--centring", centring_, "centred | off-centre | zoomed-out (camera 0)");
    app_->add_option("--size", size_, "Render size the centring is computed for (square)")
        ->check(CLI::Range(16, 1024));
    app_->add_flag("--facts", facts_,
                   "Print the compiled quantities (masses, joint axes, geoms, cameras, ...) as "
                   "JSON instead of MJCF");
    app_->add_option("--out", out_, "File to write, or - for standard output");
  }

  int Execute() override {
    if (task_.empty() && file_.empty()) {
      return ReportError({ErrorCode::kInvalidArgument, "model: give --task T or --file F"});
    }
    auto centring = categories::ParseCentring(centring_);
    if (!centring) return ReportError(centring.error());
    // A registered external task runs in another process: there is no model here to write.
    if (!task_.empty()) {
      auto tasks = suites::TaskCatalogue::Load(common_.tasks_file);
      if (!tasks) return ReportError(tasks.error());
      if (tasks->Registration(task_) != nullptr) {
        return ReportError(
            {ErrorCode::kInvalidArgument, "task '" + task_ +
                                              "' has no MuJoCo model here (a registered "
                                              "environment in another process)"});
      }
    }
    std::string text;
    if (facts_) {
      auto model = task_.empty() ? suites::mujoco::LoadModelFromFile(file_)
                                 : suites::CompileTaskModel(task_, *centring, size_, size_);
      if (!model) return ReportError(model.error());
      text = suites::mujoco::ModelFacts(**model).dump(2) + "\n";
    } else {
      auto mjcf = task_.empty() ? suites::mujoco::SaveCompiledMjcf({"", "", file_}, nullptr)
                                : suites::TaskModelMjcf(task_, *centring, size_, size_);
      if (!mjcf) return ReportError(mjcf.error());
      text = *mjcf;
    }
    if (out_ == "-") {
      fmt::print("{}", text);
      return kExitOk;
    }
    if (auto st = WriteFileAtomically(out_, text); !st) return ReportError(st.error());
    fmt::print(stderr, "wrote {}\n", out_);
    return kExitOk;
  }

 private:
  const CommonOptions& common_;
  std::string task_;
  std::string file_;
  std::string centring_ = "centred";
  int size_ = 84;
  bool facts_ = false;
  std::string out_ = "-";
};

}  // namespace

std::unique_ptr<Command> MakeModelCommand(CLI::App& app, const CommonOptions& common) {
  return std::make_unique<ModelCommand>(app, common);
}

}  // namespace eh::harness
