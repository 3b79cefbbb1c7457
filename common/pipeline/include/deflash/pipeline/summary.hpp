#pragma once
// The few lines a person reads after a run: registration quality, flash, path validation, time per stage.
#include <filesystem>
#include <string>
#include <vector>

#include "deflash/pipeline/report.hpp"

namespace deflash::pipeline {

std::string summary(const Report& report, const std::vector<std::filesystem::path>& written_files);

// Sets (or replaces) one stage's time, keeping the stages in the order they were first set, "load" first and "total" last.
void set_timing(Report& report, const std::string& stage, double ms);

}  // namespace deflash::pipeline
