// Fault injection's plan (EVALHARNESS_FAULT): which write fails, at which hit, with which error.
#include "harness/run/fault.h"

#include <gtest/gtest.h>

#include <cerrno>

namespace eh::harness {
namespace {

TEST(FaultPlan, NamesAPointAHitAndOptionallyTheErrorAWriteFailsWith) {
  FaultPlan kill = FaultPlan::Parse("checkpoint-write:2");
  EXPECT_FALSE(kill.Hit(FaultPoint::kCheckpointWrite));
  EXPECT_FALSE(kill.Hit(FaultPoint::kEvalStep));  // another point does not count
  EXPECT_TRUE(kill.Hit(FaultPoint::kCheckpointWrite));
  EXPECT_EQ(kill.error(), 0);
  FaultPlan full = FaultPlan::Parse("journal-append:1:ENOSPC");
  EXPECT_TRUE(full.Hit(FaultPoint::kJournalAppend));
  EXPECT_EQ(full.error(), ENOSPC);
  EXPECT_EQ(FaultPlan::Parse("db-store:3:EIO").error(), EIO);
  FaultPlan log = FaultPlan::Parse("loss-log-append:1:ENOSPC");
  EXPECT_FALSE(log.Hit(FaultPoint::kJournalAppend));
  EXPECT_TRUE(log.Hit(FaultPoint::kLossLogAppend));
  EXPECT_EQ(FaultPlan::Parse("report-write:1:ENOSPC").WriteFault(FaultPoint::kReportWrite), ENOSPC);
  FaultPlan merge = FaultPlan::Parse("merge-store:2:EIO");
  EXPECT_EQ(merge.WriteFault(FaultPoint::kMergeStore), 0);
  EXPECT_EQ(merge.WriteFault(FaultPoint::kMergeStore), EIO);
  // Anything malformed is no fault at all.
  for (const char* bad : {"", "db-store", "db-store:0", "db-store:1:EPERM", "nowhere:1",
                          "db-store:x", "db-store:1:"}) {
    FaultPlan none = FaultPlan::Parse(bad);
    for (int i = 0; i < 3; ++i) EXPECT_FALSE(none.Hit(FaultPoint::kDatabaseStore)) << bad;
  }
}

}  // namespace
}  // namespace eh::harness
