// deflash-robot-emulator --brand ur --listen 127.0.0.1[:PORT] [--time-scale K] [--fault NAME@SECONDS] ...
//
// An emulated robot controller in the foreground until SIGINT/SIGTERM. It prints its ports on stdout, one
// line, e.g.
//   ur dashboard=29999 secondary=30002 rtde=30004
// PORT is the dashboard port; the others keep UR's offsets (+3, +5). Without PORT: UR's own ports 29999,
// 30002, 30004; PORT 0: free ports. Faults (--fault protective-stop@4.5, drop@2, program-error@1) happen
// that many simulated seconds into a program; `emulator fault NAME` on the dashboard port injects one now.
// Only the Universal Robots controller is emulated so far (docs/robots.md).
#include <csignal>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <thread>

#include <CLI/CLI.hpp>

#include "deflash/controller/ur_emulator.hpp"
#include "deflash/core/error.hpp"

namespace {
volatile std::sig_atomic_t stop_requested = 0;
void on_signal(int) { stop_requested = 1; }
}  // namespace

int main(int argc, char** argv) {
  using namespace deflash;
  CLI::App app{"deflash-robot-emulator: an emulated robot controller on loopback (tests and demo)"};
  std::string brand, listen = "127.0.0.1";
  std::vector<std::string> faults;
  controller::UrEmulatorOptions options;
  bool local = false, manual = false, power_off = false;
  std::string ready_file;
  app.add_option("--brand", brand, "controller to emulate: ur (abb and kuka: not yet)")->required()
      ->check(CLI::IsMember({"ur", "abb", "kuka"}));
  app.add_option("--listen", listen, "HOST[:PORT] (loopback); PORT: the dashboard port, 0 for free ports");
  app.add_option("--model", options.model, "arm for joint targets (ur5e, ur10e)");
  app.add_option("--time-scale", options.time_scale, "simulated seconds per wall second")->check(CLI::PositiveNumber);
  app.add_option("--tracking-error-mm", options.tracking_error_mm, "largest TCP error in the reported pose, mm");
  app.add_option("--fault", faults, "NAME@SECONDS: protective-stop, drop, program-error");
  app.add_option("--ack-delay-ms", options.ack_delay_ms, "every reply this much late (slow acknowledgement)");
  app.add_flag("--local", local, "the controller is in local control (refuses network programs)");
  app.add_flag("--manual", manual, "the controller is in manual mode");
  app.add_flag("--power-off", power_off, "the arm is powered off");
  app.add_option("--ready-file", ready_file, "written with the ports line once listening (deploy/cell)");
  CLI11_PARSE(app, argc, argv);
  try {
    if (brand != "ur") throw Error("--brand " + brand + ": not emulated yet (only ur; docs/robots.md)");
    options.remote = !local;
    options.operational_mode = manual ? "MANUAL" : "AUTOMATIC";
    options.powered = !power_off;
    const std::size_t colon = listen.rfind(':');
    options.host = listen.substr(0, colon);
    options.base_port = colon == std::string::npos ? 29999 : std::stoi(listen.substr(colon + 1));
    for (const std::string& fault : faults) {
      const std::size_t at = fault.find('@');
      if (at == std::string::npos) throw Error("--fault " + fault + ": expected NAME@SECONDS");
      const std::string name = fault.substr(0, at);
      const double seconds = std::stod(fault.substr(at + 1));
      if (name == "protective-stop") options.protective_stop_after_s = seconds;
      else if (name == "drop") options.drop_after_s = seconds;
      else if (name == "program-error") options.program_error_after_s = seconds;
      else throw Error("--fault " + name + ": unknown (protective-stop, drop, program-error)");
    }
    controller::UrEmulator emulator(options);
    std::signal(SIGINT, on_signal);
    std::signal(SIGTERM, on_signal);
    const std::string ports = "ur dashboard=" + std::to_string(emulator.dashboard_port()) +
                              " secondary=" + std::to_string(emulator.secondary_port()) +
                              " rtde=" + std::to_string(emulator.rtde_port());
    std::cout << ports << std::endl;
    if (!ready_file.empty()) {
      std::ofstream(ready_file + ".tmp") << ports << "\n";
      std::rename((ready_file + ".tmp").c_str(), ready_file.c_str());
    }
    while (!stop_requested) std::this_thread::sleep_for(std::chrono::milliseconds(100));
    return 0;
  } catch (const std::exception& error) {
    std::cerr << "deflash-robot-emulator: " << error.what() << "\n";
    return 2;
  }
}
