#pragma once
// What registration, segmentation and pathfit share: their pipeline options (the configuration file's
// `pipeline:` section, with each job's parameters applied), and the reference model of each job.
#include <string>
#include <utility>
#include <vector>

#include "deflash/pipeline/options.hpp"
#include "deflash/pipeline/pipeline.hpp"
#include "deflash/service/reference_cache.hpp"
#include "deflash/service/service_main.hpp"

namespace deflash::service {

class PipelineStage {
 public:
  explicit PipelineStage(ServiceContext& context)
      : context_(context), base_options_(read_pipeline_options(context.config)), references_(context.participant, context.log, base_options_) {}

  // The options of a job: the configured ones with the job's parameters. Throws Error naming a bad parameter.
  pipeline::PipelineOptions options_for(const std::vector<std::pair<std::string, std::string>>& parameters) const {
    return parameters.empty() ? base_options_ : pipeline::with_parameters(base_options_, parameters);
  }

  // The job's reference model, prepared with the configured options and the job's parameters (waits for it
  // to arrive; throws Error).
  pipeline::ReferenceHandle reference_for(const std::string& model_id, const Parameters& parameters) {
    return references_.get(model_id, parameters, context_.service.reference_timeout, context_.stop);
  }

  // Both for one job (throws Error naming a bad parameter or a missing model).
  struct JobSetup {
    pipeline::PipelineOptions options;
    pipeline::ReferenceHandle reference;
  };
  JobSetup setup(const std::string& model_id, const std::vector<std::pair<std::string, std::string>>& parameters) {
    JobSetup job;
    job.options = options_for(parameters);
    job.reference = reference_for(model_id, parameters);
    return job;
  }

  // Takes arrived reference models and prepares them with the configured options (call from poll(), so that
  // a part's model is ready before its first scan arrives).
  void poll_references() { references_.poll(true); }

  ServiceContext& context() { return context_; }

 private:
  ServiceContext& context_;
  pipeline::PipelineOptions base_options_;
  ReferenceCache references_;
};

}  // namespace deflash::service
