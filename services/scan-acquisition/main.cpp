// scan-acquisition: takes job requests from the MES, reads the job's scan (a file, or one dropped into the
// hot folder) and its reference model (from the model library by part number, or the job's own file), all
// inside the configured data roots, and publishes both for the other stages (acquisition.hpp).
#include <string>
#include <vector>

#include "acquisition.hpp"
#include "deflash/service/service_main.hpp"

using namespace deflash;

int main(int argc, char** argv) {
  acquisition::AcquisitionFlags flags;
  service::ServiceDefinition definition;
  definition.stage = deflash_bus_STAGE_ACQUISITION;
  definition.name = "scan-acquisition";
  definition.description =
      "deflash scan-acquisition: reads each job's scan and reference model (inside the data roots) and publishes them";
  definition.add_flags = [&](CLI::App& app) {
    app.add_option("--data-root", flags.data_roots, "directory jobs may read scans and references from (repeatable)");
    app.add_option("--model-library", flags.model_library, "directory of reference models <part_number>.stl|.ply|.pcd");
    app.add_option("--hot-folder", flags.hot_folder, "directory the scanner drops <job id>.pcd|.ply into");
  };
  definition.make_handler = [&](service::ServiceContext& context) -> std::unique_ptr<service::StageHandler> {
    pipeline::YamlSection section = context.config.section("acquisition");
    acquisition::AcquisitionOptions options = acquisition::read_acquisition_options(section, flags);
    auto pipeline_options = service::read_pipeline_options(context.config);
    std::string roots_text;
    for (const auto& root : options.data_roots) roots_text += " " + root.string();
    context.log.info("", "data roots:" + (roots_text.empty() ? std::string(" none") : roots_text) +
                             "; model library: " + (options.model_library.empty() ? "none" : options.model_library.string()));
    return acquisition::make_acquisition(context, std::move(options), std::move(pipeline_options));
  };
  return service::service_main(argc, argv, definition);
}
