// The report's figures, drawn with cairo onto in-memory SVG surfaces (glyphs become paths, so
// the SVG needs no fonts where it is shown).
#pragma once

#include <string>
#include <utility>

#include "common/status.h"
#include "reports/report.h"

namespace eh::reports {

/// Interval estimates of one cell: a panel per aggregate, one row per agent (point and CI bar).
Result<std::string> IntervalEstimatesSvg(const CategoryRow& cell);

/// Performance profiles of one cell: fraction of runs above τ per agent, with CI bands.
Result<std::string> PerformanceProfilesSvg(const CategoryRow& cell);

/// Probability-of-improvement matrix of one cell: P(row > column) as a coloured grid.
Result<std::string> ProbabilityMatrixSvg(const CategoryRow& cell);

/// Learning curves of one cell: IQM with CI band against training steps, per agent.
Result<std::string> LearningCurvesSvg(const CategoryRow& cell);

/// One task's learning curves in a cell: each row's mean score over the task's runs at every
/// evaluation block (TaskScores::curve), on the cell's step axis.
Result<std::string> TaskCurvesSvg(const CategoryRow& cell, const std::string& task);

/// The learning-curve axis's last step and the cell's last curve point: the axis ends at the
/// harness runs' last evaluation when the cell has any (imported points past it are not drawn,
/// and the figure says how far they go), else at the imported curves' end.
std::pair<int64_t, int64_t> CurveStepRange(const CategoryRow& cell);

/// The paper's main figure as a heat-map: cells × method families, the family's best IQM.
Result<std::string> FamilyHeatmapSvg(const Report& report);

}  // namespace eh::reports
