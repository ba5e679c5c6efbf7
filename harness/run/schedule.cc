// Which episode a run plays next (Schedule, NextEpisode): the evaluation blocks and training
// episodes of its budget, walked over the episodes already stored.
#include <fcntl.h>
#include <fmt/format.h>
#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <optional>
#include <thread>

#include "agents/external/external_agent.h"
#include "categories/tasks.h"
#include "harness/run/runner.h"
#include "harness/run/seeds.h"
#include "results_db/episode_journal.h"
#include "suites/external/task_registrations.h"
#include "suites/registry.h"

namespace eh::harness {

namespace {

Error Mismatch(const std::string& what) {
  return Error{ErrorCode::kInternal, "stored episodes do not match the run's schedule: " + what};
}

}  // namespace

Schedule::Schedule(const RunConfig& config, const std::vector<db::EpisodeRecord>& stored)
    : budget_steps_(config.budget_steps),
      eval_every_(config.eval_every),
      eval_episodes_(config.eval_episodes),
      next_eval_(config.eval_every > 0 ? config.eval_every : INT64_MAX) {
  for (const auto& e : stored) {
    if (e.phase == db::Phase::kTrain) {
      train_[e.index] = e.length;
    } else {
      eval_[e.index] = e.eval_step;
    }
  }
}

Result<Schedule> Schedule::Resume(const RunConfig& config,
                                  const std::vector<db::EpisodeRecord>& stored) {
  Schedule s(config, stored);
  EH_TRY(s.Walk());
  return s;
}

void Schedule::FinishTrain(int64_t length) {
  steps_ += length;
  ++ti_;
  if (steps_ >= next_eval_ && steps_ < budget_steps_) {
    block_at_ = steps_, block_left_ = eval_episodes_;
    next_eval_ = (steps_ / eval_every_ + 1) * eval_every_;
  }
}

Status Schedule::Walk() {
  for (;;) {
    if (block_at_ >= 0) {  // inside an evaluation block
      if (block_left_ == 0) {
        block_at_ = -1;
        continue;
      }
      ++lookups_;
      auto it = eval_.find(ei_);
      if (it == eval_.end()) {
        next_ = ScheduledEpisode{db::Phase::kEval, ei_, block_at_};
        return {};
      }
      if (it->second != block_at_)
        return tl::unexpected(Mismatch(fmt::format("eval episode {}", ei_)));
      ++ei_, --block_left_;
      continue;
    }
    if (steps_ < budget_steps_) {
      ++lookups_;
      auto it = train_.find(ti_);
      if (it == train_.end()) {
        if (!eval_.empty() && std::prev(eval_.end())->first >= ei_) {
          return tl::unexpected(Mismatch("eval episodes stored ahead of training"));
        }
        next_ = ScheduledEpisode{db::Phase::kTrain, ti_, -1};
        return {};
      }
      FinishTrain(it->second);
      continue;
    }
    if (!final_block_done_) {  // the final evaluation, after the budget is spent
      final_block_done_ = true;
      block_at_ = steps_, block_left_ = eval_episodes_;
      continue;
    }
    if (static_cast<int64_t>(train_.size()) + played_train_ != ti_ ||
        static_cast<int64_t>(eval_.size()) + played_eval_ != ei_) {
      return tl::unexpected(Mismatch("more episodes stored than the schedule has"));
    }
    next_.reset();
    return {};
  }
}

Status Schedule::Advance(int64_t length) {
  if (!next_) return Fail(ErrorCode::kInternal, "Schedule::Advance past the end of the run");
  if (next_->phase == db::Phase::kTrain) {
    ++played_train_;
    FinishTrain(length);
  } else {
    ++played_eval_;
    ++ei_, --block_left_;
  }
  next_.reset();
  return Walk();
}

Result<std::optional<ScheduledEpisode>> NextEpisode(const RunConfig& config,
                                                    const std::vector<db::EpisodeRecord>& done) {
  auto s = Schedule::Resume(config, done);
  EH_TRY(s);
  return s->next();
}

}  // namespace eh::harness
