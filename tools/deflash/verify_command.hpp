#pragma once
// deflash verify: a post-grind scan against the job it was ground by (verify_command.cpp).
#include <filesystem>

#include <CLI/CLI.hpp>

#include "deflash/verify/verify.hpp"

struct VerifyCommand {
  std::filesystem::path reference_file, scan_file, of_dir, out_dir, config_file;
  deflash::verify::VerifyOptions options;
  bool quiet = false;
};

CLI::App* add_verify_command(CLI::App& app, VerifyCommand& command);
// Exit status: 0 passed; 3 measured, not passed (verify.json has the re-grind plan); 1 could not measure
// (the reason printed and in verify.json); 2 a wrong command line or configuration.
int verify_command(const VerifyCommand& command);
