#include "shm/parameter_store.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <new>
#include <stdexcept>
#include <system_error>

#include "core/process_identity.hpp"
#include "shm/segment.hpp"

namespace quadcrl::shm {

namespace bip = boost::interprocess;
using namespace segment;

namespace {

[[noreturn]] void rethrow_as_system_error(const bip::interprocess_exception& e, const std::string& what) {
  const int native = e.get_native_error();
  throw std::system_error(native != 0 ? native : EIO, std::generic_category(), what + ": " + e.what());
}

// Gives the segment its pages now: a full /dev/shm is then this one clear error, not a SIGBUS
// in whichever process first touches a page that cannot be had.
void reserve(const bip::shared_memory_object& object, std::size_t bytes, const std::string& name) {
  const int error = ::posix_fallocate(object.get_mapping_handle().handle, 0, static_cast<off_t>(bytes));
  if (error != 0)
    throw std::system_error(error, std::generic_category(),
                            "reserve " + std::to_string(bytes) + " bytes of shared memory for " + name +
                                (error == ENOSPC ? " (/dev/shm is full: see df /dev/shm)" : ""));
}

void validate_job_id(const std::string& id) {
  if (id.empty() || id.size() > 64 ||
      id.find_first_not_of("ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789_-") != std::string::npos)
    throw std::invalid_argument("job id '" + id + "' must be 1-64 characters of [A-Za-z0-9_-]");
}

std::span<float> floats(void* base, std::size_t offset, std::int64_t count) {
  return {reinterpret_cast<float*>(static_cast<char*>(base) + offset), static_cast<std::size_t>(count)};
}

// Whole copies load with acquire and store with release (plain moves on x86, as relaxed
// ones): that orders a publish's values after its odd sequence value and a snapshot's
// second look at the sequence after its values (begin_publish) without fences, which
// ThreadSanitizer does not model.
void copy_out(std::span<float> from, std::span<float> out) {
  if (out.size() != from.size()) throw std::invalid_argument("parameter store: buffer size does not match the segment");
  for (std::size_t i = 0; i < from.size(); ++i) out[i] = std::atomic_ref<float>(from[i]).load(std::memory_order_acquire);
}

void copy_in(std::span<float> to, std::span<const float> values) {
  if (values.size() != to.size()) throw std::invalid_argument("parameter store: buffer size does not match the segment");
  for (std::size_t i = 0; i < to.size(); ++i) std::atomic_ref<float>(to[i]).store(values[i], std::memory_order_release);
}

void accumulate(std::span<float> to, std::span<const float> delta, Accumulate mode) {
  if (delta.size() != to.size()) throw std::invalid_argument("parameter store: delta size does not match the segment");
  if (mode == Accumulate::kLossless) {
    for (std::size_t i = 0; i < to.size(); ++i) std::atomic_ref<float>(to[i]).fetch_add(delta[i], std::memory_order_relaxed);
    return;
  }
  // HOGWILD: a load and a store, no read-modify-write; a concurrent add may be lost.
  for (std::size_t i = 0; i < to.size(); ++i) {
    std::atomic_ref<float> x(to[i]);
    x.store(x.load(std::memory_order_relaxed) + delta[i], std::memory_order_relaxed);
  }
}

}  // namespace

void StoreLayout::validate() const {
  constexpr std::int64_t kMaxFloats = std::int64_t{1} << 30;
  if (theta_count < 1 || theta_count > kMaxFloats || phi_count < 0 || phi_count > kMaxFloats)
    throw std::invalid_argument("parameter store: θ must hold 1..2^30 floats and φ 0..2^30");
  if (worker_count < 1 || worker_count > kMaxWorkers)
    throw std::invalid_argument("parameter store: worker count must be in [1, " + std::to_string(kMaxWorkers) + "]");
  if (metrics_capacity < 1 || metrics_capacity > (1 << 20))
    throw std::invalid_argument("parameter store: metrics capacity must be in [1, 2^20]");
  if (statistics_size < 0 || statistics_size > 65536)
    throw std::invalid_argument("parameter store: statistics size must be in [0, 65536]");
  if (sync_buffer_size < 0 || sync_buffer_size > kMaxFloats)
    throw std::invalid_argument("parameter store: sync buffer size must be in [0, 2^30]");
}

std::string ParameterStore::segment_name(const std::string& job_id) {
  validate_job_id(job_id);
  return "quadcrl." + job_id;
}

bool ParameterStore::remove(const std::string& job_id) { return bip::shared_memory_object::remove(segment_name(job_id).c_str()); }

ParameterStore ParameterStore::create(const std::string& job_id, const StoreLayout& layout) {
  layout.validate();
  const std::string name = segment_name(job_id);
  const Offsets off = offsets_of(layout);
  auto mapping = std::make_unique<Mapping>();
  for (int attempt = 0;; ++attempt) {
    try {
      mapping->object = bip::shared_memory_object(bip::create_only, name.c_str(), bip::read_write, bip::permissions(0600));
      break;
    } catch (const bip::interprocess_exception& e) {
      if (e.get_error_code() != bip::already_exists_error || attempt > 0) rethrow_as_system_error(e, "create " + name);
    }
    // It exists: take it over only if whoever created it is gone.
    bip::shared_memory_object existing(bip::open_only, name.c_str(), bip::read_only);
    bip::offset_t size = 0;
    existing.get_size(size);
    if (static_cast<std::size_t>(size) < sizeof(SegmentHeader))
      throw std::runtime_error("shared memory " + name + " exists but is no quadcrl segment; remove /dev/shm/" + name);
    bip::mapped_region peek(existing, bip::read_only, 0, sizeof(SegmentHeader));
    const auto* h = static_cast<const SegmentHeader*>(peek.get_address());
    if (std::memcmp(h->magic, kMagic, sizeof kMagic) != 0)
      throw std::runtime_error("shared memory " + name + " exists but is no quadcrl segment; remove /dev/shm/" + name);
    if (process_alive(h->creator_pid, h->creator_start_ticks))
      throw std::runtime_error("shared memory " + name + " is in use by the job of pid " + std::to_string(h->creator_pid));
    bip::shared_memory_object::remove(name.c_str());  // stale: its creator died
  }
  try {
    mapping->object.truncate(static_cast<bip::offset_t>(off.total));
    reserve(mapping->object, off.total, name);
    mapping->region = bip::mapped_region(mapping->object, bip::read_write);
  } catch (const bip::interprocess_exception& e) {
    bip::shared_memory_object::remove(name.c_str());
    rethrow_as_system_error(e, "size " + name);
  } catch (const std::system_error&) {
    bip::shared_memory_object::remove(name.c_str());
    throw;
  }
  char* base = mapping->base();
  auto* header = new (base) SegmentHeader{};
  for (int w = 0; w < layout.worker_count; ++w) new (base + off.slots + w * sizeof(WorkerSlot)) WorkerSlot{};
  for (int r = 0; r < layout.metrics_capacity; ++r) new (base + off.ring + r * sizeof(RingEntry)) RingEntry{};
  init_statistics(*new (base + off.statistics) Statistics{}, name);
  header->layout_version = kLayoutVersion;
  header->total_bytes = off.total;
  header->layout = layout;
  header->creator_pid = ::getpid();
  header->creator_start_ticks = process_start_ticks(::getpid());
  // Last, each byte a release store (after everything above): attachers check it first.
  for (std::size_t i = 0; i < sizeof kMagic; ++i)
    std::atomic_ref<char>(header->magic[i]).store(kMagic[i], std::memory_order_release);
  return ParameterStore(std::move(mapping), layout, true, job_id);
}

ParameterStore ParameterStore::attach(const std::string& job_id, const StoreLayout& expected) {
  expected.validate();
  const std::string name = segment_name(job_id);
  auto mapping = std::make_unique<Mapping>();
  try {
    mapping->object = bip::shared_memory_object(bip::open_only, name.c_str(), bip::read_write);
    mapping->region = bip::mapped_region(mapping->object, bip::read_write);
  } catch (const bip::interprocess_exception& e) {
    rethrow_as_system_error(e, "attach " + name);
  }
  const std::size_t size = mapping->region.get_size();
  const SegmentHeader& h = mapping->header();
  auto refuse = [&](const std::string& why) { throw std::runtime_error("attach " + name + ": " + why); };
  if (size < sizeof(SegmentHeader) || std::memcmp(h.magic, kMagic, sizeof kMagic) != 0) refuse("not a quadcrl segment");
  if (h.layout_version != kLayoutVersion)
    refuse("layout version " + std::to_string(h.layout_version) + ", this build uses " + std::to_string(kLayoutVersion));
  if (!(h.layout == expected))
    refuse("sizes differ (segment: θ " + std::to_string(h.layout.theta_count) + ", φ " + std::to_string(h.layout.phi_count) +
           ", " + std::to_string(h.layout.worker_count) + " workers; expected θ " + std::to_string(expected.theta_count) +
           ", φ " + std::to_string(expected.phi_count) + ", " + std::to_string(expected.worker_count) + " workers)");
  if (h.total_bytes != size || offsets_of(expected).total != size) refuse("segment size does not match its layout");
  return ParameterStore(std::move(mapping), expected, false, job_id);
}

ParameterStore::ParameterStore(std::unique_ptr<Mapping> mapping, const StoreLayout& layout, bool owner, std::string job_id)
    : mapping_(std::move(mapping)), layout_(layout), owner_(owner), job_id_(std::move(job_id)) {}

ParameterStore::ParameterStore(ParameterStore&&) noexcept = default;
ParameterStore& ParameterStore::operator=(ParameterStore&&) noexcept = default;

ParameterStore::~ParameterStore() {
  if (mapping_ && owner_) bip::shared_memory_object::remove(("quadcrl." + job_id_).c_str());
}

std::atomic<std::int64_t>& ParameterStore::env_steps() { return mapping_->header().env_steps; }
std::atomic<std::int64_t>& ParameterStore::updates() { return mapping_->header().updates; }
std::atomic<std::int64_t>& ParameterStore::version() { return mapping_->header().version; }

void ParameterStore::request_stop() { mapping_->header().stop.store(1, std::memory_order_release); }
bool ParameterStore::stop_requested() const { return mapping_->header().stop.load(std::memory_order_acquire) != 0; }

WorkerSlot& ParameterStore::slot(int worker) {
  if (worker < 0 || worker >= layout_.worker_count)
    throw std::out_of_range("parameter store: no worker slot " + std::to_string(worker));
  return *reinterpret_cast<WorkerSlot*>(mapping_->base() + offsets_of(layout_).slots + worker * sizeof(WorkerSlot));
}

SyncControl& ParameterStore::sync_control() { return mapping_->header().sync; }

std::span<double> ParameterStore::sync_buffer(int worker) {
  if (worker < 0 || worker >= layout_.worker_count)
    throw std::out_of_range("parameter store: no sync buffer " + std::to_string(worker));
  const std::size_t size = static_cast<std::size_t>(layout_.sync_buffer_size);
  return {reinterpret_cast<double*>(mapping_->base() + offsets_of(layout_).sync) + worker * size, size};
}

void ParameterStore::read_theta(std::span<float> out) const {
  copy_out(floats(mapping_->base(), offsets_of(layout_).theta, layout_.theta_count), out);
}
void ParameterStore::read_phi(std::span<float> out) const {
  copy_out(floats(mapping_->base(), offsets_of(layout_).phi, layout_.phi_count), out);
}
void ParameterStore::write_theta(std::span<const float> v) {
  copy_in(floats(mapping_->base(), offsets_of(layout_).theta, layout_.theta_count), v);
}
void ParameterStore::write_phi(std::span<const float> v) {
  copy_in(floats(mapping_->base(), offsets_of(layout_).phi, layout_.phi_count), v);
}
void ParameterStore::add_theta(std::span<const float> d, Accumulate mode) {
  accumulate(floats(mapping_->base(), offsets_of(layout_).theta, layout_.theta_count), d, mode);
}
void ParameterStore::add_phi(std::span<const float> d, Accumulate mode) {
  accumulate(floats(mapping_->base(), offsets_of(layout_).phi, layout_.phi_count), d, mode);
}

}  // namespace quadcrl::shm
