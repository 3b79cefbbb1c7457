#include <chrono>
#include <string>
#include <utility>
#include <vector>

#include "deflash/dds/entity.hpp"
#include "deflash/dds/error.hpp"
#include "deflash/dds/reader.hpp"
#include "deflash/dds/writer.hpp"

namespace deflash::dds {
namespace {

using std::chrono::nanoseconds;
using std::chrono::steady_clock;

// The likely cause of a return code for the person reading the message.
std::string hint_for(dds_return_t rc) {
  switch (rc) {
    case DDS_RETCODE_BAD_PARAMETER:
    case DDS_RETCODE_ALREADY_DELETED:
      return "an entity that no longer exists (deleted, or its participant or domain was), or an invalid argument";
    case DDS_RETCODE_PRECONDITION_NOT_MET:
      // Also what Cyclone returns for any handle once every domain is gone and it has shut down.
      return "a precondition failed: e.g. the entity, its participant or domain no longer exists";
    case DDS_RETCODE_TIMEOUT:
      return "matched readers did not acknowledge within the QoS's max_blocking_time "
             "(a reader that stopped taking, or a slow link)";
    case DDS_RETCODE_OUT_OF_RESOURCES:
      return "a resource limit of the QoS (or of memory) was reached";
    case DDS_RETCODE_NOT_ALLOWED_BY_SECURITY:
      return "this participant's DDS Security permissions do not allow it (its identity's permissions.xml, "
             "made by deploy/security: docs/security.md)";
    case DDS_RETCODE_INCONSISTENT_POLICY:
      return "the QoS policies contradict each other (e.g. a keep-last depth above max_samples_per_instance)";
    default:
      return {};
  }
}

const char* policy_name(std::uint32_t policy) {
  switch (policy) {
    case DDS_DURABILITY_QOS_POLICY_ID:
      return "durability";
    case DDS_DEADLINE_QOS_POLICY_ID:
      return "deadline";
    case DDS_LATENCYBUDGET_QOS_POLICY_ID:
      return "latency budget";
    case DDS_OWNERSHIP_QOS_POLICY_ID:
      return "ownership";
    case DDS_LIVELINESS_QOS_POLICY_ID:
      return "liveliness";
    case DDS_PARTITION_QOS_POLICY_ID:
      return "partition";
    case DDS_RELIABILITY_QOS_POLICY_ID:
      return "reliability";
    case DDS_DESTINATIONORDER_QOS_POLICY_ID:
      return "destination order";
    case DDS_PRESENTATION_QOS_POLICY_ID:
      return "presentation";
    case DDS_DATA_REPRESENTATION_QOS_POLICY_ID:
      return "data representation";
    case DDS_TYPE_CONSISTENCY_ENFORCEMENT_QOS_POLICY_ID:
      return "type consistency";
    default:
      return "another policy";
  }
}

// Why endpoints that were discovered did not match, from an incompatible-QoS status; empty if none did.
std::string mismatch_reason(std::uint32_t incompatible_count, std::uint32_t last_policy, const char* peers) {
  if (incompatible_count == 0) return {};
  if (last_policy == DDS_TYPE_CONSISTENCY_ENFORCEMENT_QOS_POLICY_ID) {
    return std::string(peers) +
           " of this topic name were found that use another type: a topic name carries one "
           "bus type (see idl/)";
  }
  return std::string(peers) + " of this topic were found with an incompatible QoS (" + policy_name(last_policy) +
         "): readers and writers of a topic must use the same preset (docs/qos.md)";
}

[[noreturn]] void fail(dds_return_t rc, const std::string& doing) { throw Error(rc, doing, hint_for(rc)); }

std::string on_topic(const char* verb, const std::string& topic_name) {
  return std::string(verb) + " topic '" + topic_name + "'";
}

std::string abbreviated(const std::string& text, std::size_t max_length = 160) {
  return text.size() <= max_length ? text : text.substr(0, max_length) + "...";
}

// Waits until count_now() >= count, waking on the entity's `status` (a *_MATCHED status).
// On timeout, explain_mismatch() says why discovered peers did not match; if it has a reason the wait throws
// (a configuration error, waiting longer will not help) instead of returning false.
template <typename CountNow, typename ExplainMismatch>
bool wait_for_matches(dds_entity_t entity, std::uint32_t status, std::uint32_t count, nanoseconds timeout,
                      CountNow count_now, ExplainMismatch explain_mismatch, const std::string& doing) {
  const dds_entity_t participant = dds_get_participant(entity);
  if (participant < 0) fail(participant, doing);
  const dds_entity_t waitset_handle = dds_create_waitset(participant);
  if (waitset_handle < 0) fail(waitset_handle, doing);
  const Entity waitset(waitset_handle);

  std::uint32_t mask = 0;
  if (const dds_return_t rc = dds_get_status_mask(entity, &mask); rc < 0) fail(rc, doing);
  if (const dds_return_t rc = dds_set_status_mask(entity, mask | status); rc < 0) fail(rc, doing);
  if (const dds_return_t rc = dds_waitset_attach(waitset.handle(), entity, entity); rc < 0) fail(rc, doing);

  // Beyond a century the deadline arithmetic could overflow; treat it as forever.
  const bool infinite = timeout >= std::chrono::hours(24 * 365 * 100);
  const auto deadline = infinite ? steady_clock::time_point::max() : steady_clock::now() + timeout;
  for (;;) {
    // Reading the status resets its "changed" flag, so a match after this point wakes the wait below.
    if (count_now() >= count) return true;
    dds_duration_t wait = DDS_INFINITY;
    if (!infinite) {
      const nanoseconds remaining = deadline - steady_clock::now();
      if (remaining <= nanoseconds::zero()) {
        if (const std::string reason = explain_mismatch(); !reason.empty())
          throw Error(DDS_RETCODE_TIMEOUT, doing, reason);
        return false;
      }
      wait = to_dds_duration(remaining);
    }
    if (const dds_return_t rc = dds_waitset_wait(waitset.handle(), nullptr, 0, wait); rc < 0) fail(rc, doing);
  }
}

}  // namespace

Entity& Entity::operator=(Entity&& other) noexcept {
  if (this != &other) {
    reset();
    handle_ = other.release();
  }
  return *this;
}

void Entity::reset() noexcept {
  if (handle_ > 0) {
    // Fails (harmlessly) when a parent was deleted first, which already deleted this entity.
    (void)dds_delete(handle_);
  }
  handle_ = 0;
}

std::string config_file_uri(const std::string& path) { return "file://" + path; }

Domain::Domain(dds_domainid_t id, const std::string& config) : id_(id) {
  const dds_entity_t handle = dds_create_domain(id, config.c_str());
  if (handle < 0) {
    std::string hint;
    if (handle == DDS_RETCODE_PRECONDITION_NOT_MET) {
      hint = "this process already has domain " + std::to_string(id) + " (created explicitly or by a participant)";
    } else {
      hint =
          "Cyclone printed the reason on stderr: usually an invalid configuration, or a domain id whose "
          "ports fall outside 0..65535 (see deploy/cyclonedds/README.md)";
    }
    throw Error(handle, "creating domain " + std::to_string(id) + " from configuration '" + abbreviated(config) + "'",
                hint);
  }
  entity_ = Entity(handle);
}

Participant::Participant(dds_domainid_t domain, const Qos* qos) : domain_id_(domain) {
  const dds_entity_t handle = dds_create_participant(domain, qos ? qos->get() : nullptr, nullptr);
  const std::string which = domain == DDS_DOMAIN_DEFAULT ? "the default domain" : "domain " + std::to_string(domain);
  if (handle < 0) {
    throw Error(handle, "creating a participant in " + which,
                "Cyclone printed the reason on stderr: usually the configuration (CYCLONEDDS_URI), no free "
                "participant index, or a domain id whose ports fall outside 0..65535");
  }
  entity_ = Entity(handle);
  if (const dds_return_t rc = dds_get_domainid(handle, &domain_id_); rc < 0) {
    fail(rc, "getting the domain id of a participant in " + which);
  }
}

namespace detail {

dds_entity_t create_topic(const Participant& participant, const dds_topic_descriptor_t& descriptor,
                          const std::string& name, const Qos* qos) {
  const std::string doing = "creating topic '" + name + "' of type " + descriptor.m_typename;
  // Cyclone 0.10 accepts one topic name with several types (their readers and writers just never match);
  // within a participant that is always a mistake, so say so now rather than as a silent non-match later.
  if (const dds_entity_t existing =
          dds_find_topic(DDS_FIND_SCOPE_PARTICIPANT, participant.handle(), name.c_str(), nullptr, 0);
      existing > 0) {
    char existing_type[256] = {};
    const dds_return_t rc = dds_get_type_name(existing, existing_type, sizeof existing_type);
    (void)dds_delete(existing);  // dds_find_topic returns a new handle to the same topic
    if (rc >= 0 && std::string(existing_type) != descriptor.m_typename) {
      throw Error(DDS_RETCODE_PRECONDITION_NOT_MET, doing,
                  "this participant already has topic '" + name + "' of type " + existing_type +
                      "; a topic name carries one bus type");
    }
  }
  const dds_entity_t handle =
      dds_create_topic(participant.handle(), &descriptor, name.c_str(), qos ? qos->get() : nullptr, nullptr);
  if (handle < 0) {
    std::string hint = hint_for(handle);
    if (handle == DDS_RETCODE_PRECONDITION_NOT_MET) {
      hint = "a topic of this name already exists in this participant with conflicting settings";
    } else if (handle == DDS_RETCODE_BAD_PARAMETER) {
      hint = "an invalid topic name, or the participant no longer exists";
    }
    throw Error(handle, doing, hint);
  }
  return handle;
}

// --- writer ---

UntypedWriter::UntypedWriter(const Participant& participant, dds_entity_t topic, const std::string& topic_name,
                             const Qos& qos)
    : topic_name_(topic_name) {
  const dds_entity_t handle = dds_create_writer(participant.handle(), topic, qos.get(), nullptr);
  if (handle < 0) fail(handle, on_topic("creating a writer for", topic_name_));
  entity_ = Entity(handle);
}

void UntypedWriter::write(const void* sample) {
  if (const dds_return_t rc = dds_write(entity_.handle(), sample); rc < 0)
    fail(rc, on_topic("writing to", topic_name_));
}

void UntypedWriter::write(const void* sample, dds_time_t source_timestamp) {
  if (const dds_return_t rc = dds_write_ts(entity_.handle(), sample, source_timestamp); rc < 0) {
    fail(rc, on_topic("writing to", topic_name_));
  }
}

void UntypedWriter::dispose(const void* key) {
  if (const dds_return_t rc = dds_dispose(entity_.handle(), key); rc < 0) {
    fail(rc, on_topic("disposing an instance of", topic_name_));
  }
}

void UntypedWriter::unregister_instance(const void* key) {
  if (const dds_return_t rc = dds_unregister_instance(entity_.handle(), key); rc < 0) {
    fail(rc, on_topic("unregistering an instance of", topic_name_));
  }
}

std::uint32_t UntypedWriter::matched_readers() const {
  dds_publication_matched_status_t status{};
  if (const dds_return_t rc = dds_get_publication_matched_status(entity_.handle(), &status); rc < 0) {
    fail(rc, on_topic("getting the matched readers of the writer for", topic_name_));
  }
  return status.current_count;
}

bool UntypedWriter::wait_for_readers(std::uint32_t count, nanoseconds timeout) {
  const auto explain_mismatch = [this] {
    dds_offered_incompatible_qos_status_t incompatible{};
    if (dds_get_offered_incompatible_qos_status(entity_.handle(), &incompatible) < 0) return std::string();
    return mismatch_reason(incompatible.total_count, incompatible.last_policy_id, "readers");
  };
  return wait_for_matches(
      entity_.handle(), DDS_PUBLICATION_MATCHED_STATUS, count, timeout, [this] { return matched_readers(); },
      explain_mismatch, on_topic("waiting for readers of", topic_name_));
}

bool UntypedWriter::wait_for_acks(nanoseconds timeout) {
  const dds_return_t rc = dds_wait_for_acks(entity_.handle(), to_dds_duration(timeout));
  if (rc == DDS_RETCODE_TIMEOUT) return false;
  if (rc < 0) fail(rc, on_topic("waiting for acknowledgements on", topic_name_));
  return true;
}

// --- reader ---

Loan::Loan(Loan&& other) noexcept
    : reader_(other.reader_),
      samples_(std::move(other.samples_)),
      infos_(std::move(other.infos_)),
      count_(std::exchange(other.count_, 0)) {}

Loan& Loan::operator=(Loan&& other) noexcept {
  if (this != &other) {
    give_back();
    reader_ = other.reader_;
    samples_ = std::move(other.samples_);
    infos_ = std::move(other.infos_);
    count_ = std::exchange(other.count_, 0);
  }
  return *this;
}

void Loan::give_back() noexcept {
  if (count_ > 0) {
    // Fails (harmlessly) if the reader was deleted meanwhile: that already freed the loaned samples.
    (void)dds_return_loan(reader_, samples_.data(), static_cast<std::int32_t>(count_));
  }
  count_ = 0;
}

UntypedReader::UntypedReader(const Participant& participant, dds_entity_t topic, const std::string& topic_name,
                             const Qos& qos)
    : topic_name_(topic_name) {
  const std::string doing = on_topic("creating a reader for", topic_name_);
  const dds_entity_t reader = dds_create_reader(participant.handle(), topic, qos.get(), nullptr);
  if (reader < 0) fail(reader, doing);
  reader_ = Entity(reader);

  // One waitset per reader, created once: wait_for_data is on the hot path of every service loop. The read
  // condition is a child of the reader and goes with it.
  const dds_entity_t condition = dds_create_readcondition(reader, DDS_ANY_STATE);
  if (condition < 0) fail(condition, doing);
  const dds_entity_t waitset = dds_create_waitset(participant.handle());
  if (waitset < 0) fail(waitset, doing);
  data_waitset_ = Entity(waitset);
  if (const dds_return_t rc = dds_waitset_attach(waitset, condition, reader); rc < 0) fail(rc, doing);
}

bool UntypedReader::wait_for_data(nanoseconds timeout) {
  const dds_return_t rc = dds_waitset_wait(data_waitset_.handle(), nullptr, 0, to_dds_duration(timeout));
  if (rc < 0) fail(rc, on_topic("waiting for data on", topic_name_));
  return rc > 0;
}

Loan UntypedReader::take(std::uint32_t max_samples) {
  require(max_samples >= 1, "taking from topic '" + topic_name_ + "': max_samples must be at least 1");
  // Null pointers ask Cyclone to lend its own sample buffers rather than fill ours.
  std::vector<void*> samples(max_samples, nullptr);
  std::vector<dds_sample_info_t> infos(max_samples);
  const dds_return_t count = dds_take(reader_.handle(), samples.data(), infos.data(), max_samples, max_samples);
  if (count < 0) fail(count, on_topic("taking from", topic_name_));
  return Loan(reader_.handle(), std::move(samples), std::move(infos), static_cast<std::size_t>(count));
}

std::uint32_t UntypedReader::matched_writers() const {
  dds_subscription_matched_status_t status{};
  if (const dds_return_t rc = dds_get_subscription_matched_status(reader_.handle(), &status); rc < 0) {
    fail(rc, on_topic("getting the matched writers of the reader for", topic_name_));
  }
  return status.current_count;
}

bool UntypedReader::wait_for_writers(std::uint32_t count, nanoseconds timeout) {
  const auto explain_mismatch = [this] {
    dds_requested_incompatible_qos_status_t incompatible{};
    if (dds_get_requested_incompatible_qos_status(reader_.handle(), &incompatible) < 0) return std::string();
    return mismatch_reason(incompatible.total_count, incompatible.last_policy_id, "writers");
  };
  return wait_for_matches(
      reader_.handle(), DDS_SUBSCRIPTION_MATCHED_STATUS, count, timeout, [this] { return matched_writers(); },
      explain_mismatch, on_topic("waiting for writers of", topic_name_));
}

}  // namespace detail
}  // namespace deflash::dds
