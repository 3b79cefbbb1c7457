#pragma once
// Binds each idlc-generated bus type (idl/*.idl, C structs) to its type descriptor and to the topic name the
// bus contract gives it. Topic<T>, Writer<T> and Reader<T> accept exactly the types bound here; a type
// without a binding fails to compile with "incomplete type TopicDescriptor<...>".
#include <dds/dds.h>

#include "cloud.h"
#include "job.h"
#include "presence.h"

namespace deflash::dds {

template <typename T>
struct TopicDescriptor;  // specialised below, one per topic type

template <>
struct TopicDescriptor<deflash_bus_JobRequest> {
  static const dds_topic_descriptor_t& descriptor() noexcept { return deflash_bus_JobRequest_desc; }
  static constexpr const char* topic_name = deflash_bus_TOPIC_JOB_REQUEST;
};

template <>
struct TopicDescriptor<deflash_bus_JobStatus> {
  static const dds_topic_descriptor_t& descriptor() noexcept { return deflash_bus_JobStatus_desc; }
  static constexpr const char* topic_name = deflash_bus_TOPIC_JOB_STATUS;
};

template <>
struct TopicDescriptor<deflash_bus_PointCloudSample> {
  static const dds_topic_descriptor_t& descriptor() noexcept { return deflash_bus_PointCloudSample_desc; }
  static constexpr const char* topic_name = deflash_bus_TOPIC_POINT_CLOUD;
};

template <>
struct TopicDescriptor<deflash_bus_WorkerHeartbeat> {
  static const dds_topic_descriptor_t& descriptor() noexcept { return deflash_bus_WorkerHeartbeat_desc; }
  static constexpr const char* topic_name = deflash_bus_TOPIC_WORKER_HEARTBEAT;
};

}  // namespace deflash::dds
