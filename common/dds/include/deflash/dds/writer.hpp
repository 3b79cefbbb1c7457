#pragma once
// Writer<T>: publishes samples of bus type T. Every failure throws deflash::dds::Error naming the topic.
#include <dds/dds.h>

#include <chrono>
#include <cstdint>
#include <string>

#include "deflash/dds/entity.hpp"
#include "deflash/dds/qos.hpp"

namespace deflash::dds {

namespace detail {
// The type-independent part of Writer<T>, working on untyped sample pointers.
class UntypedWriter {
 public:
  UntypedWriter(const Participant& participant, dds_entity_t topic, const std::string& topic_name, const Qos& qos);

  void write(const void* sample);
  void write(const void* sample, dds_time_t source_timestamp);
  void dispose(const void* key);
  void unregister_instance(const void* key);
  bool wait_for_readers(std::uint32_t count, std::chrono::nanoseconds timeout);
  bool wait_for_acks(std::chrono::nanoseconds timeout);
  std::uint32_t matched_readers() const;

  dds_entity_t handle() const noexcept { return entity_.handle(); }
  const std::string& topic_name() const noexcept { return topic_name_; }

 private:
  std::string topic_name_;
  Entity entity_;
};
}  // namespace detail

template <typename T>
class Writer {
 public:
  Writer(const Participant& participant, const Topic<T>& topic, const Qos& qos)
      : core_(participant, topic.handle(), topic.name(), qos) {}

  // Serializes `sample` (straight from any memory its sequences borrow, see fields.hpp) and sends it to
  // every matched reader. Reliable writers may block up to the QoS's max_blocking_time, then throw Timeout.
  void write(const T& sample) { core_.write(&sample); }
  // The same with an explicit source timestamp (ns since the Unix epoch, like the bus's TimeNs fields).
  void write(const T& sample, dds_time_t source_timestamp) { core_.write(&sample, source_timestamp); }

  // Ends the instance identified by the key fields of `key` (other fields are ignored): readers see it as
  // disposed; late joiners of a transient-local topic get at most that disposal, no longer the data.
  void dispose(const T& key) { core_.dispose(&key); }
  // This writer stops updating the instance: it releases its resources for the instance; readers see
  // "no writers" once no writer is left (and "disposed" if the QoS autodisposes).
  void unregister_instance(const T& key) { core_.unregister_instance(&key); }

  // Waits until at least `count` readers match this writer (publication-matched status). False on timeout;
  // throws Error instead if readers were discovered that cannot match (another type under this topic name,
  // or an incompatible QoS), since waiting longer would not help.
  bool wait_for_readers(std::uint32_t count, std::chrono::nanoseconds timeout) {
    return core_.wait_for_readers(count, timeout);
  }
  // Waits until every matched reliable reader has acknowledged everything written. False on timeout.
  bool wait_for_acks(std::chrono::nanoseconds timeout) { return core_.wait_for_acks(timeout); }
  std::uint32_t matched_readers() const { return core_.matched_readers(); }

  dds_entity_t handle() const noexcept { return core_.handle(); }
  const std::string& topic_name() const noexcept { return core_.topic_name(); }

 private:
  detail::UntypedWriter core_;
};

}  // namespace deflash::dds
