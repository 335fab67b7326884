// RecordStore: fixed-size records in memory up to a budget, beyond it in an
// unlinked spill file read back through an LRU cache of fixed-size blocks
// (pread). Appends cost O(1) and one block write per full block; a read costs
// O(1), plus one block read on a cache miss.
#include "input/vertex_store.h"

#include <atomic>
#include <cassert>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <system_error>

#include <fcntl.h>
#include <unistd.h>

#include "input/mesh_reader.h"  // InputError

namespace tessera {

namespace {

std::uint64_t nextSpillNumber() {
  static std::atomic<std::uint64_t> counter{0};
  return ++counter;
}

}  // namespace

RecordStore::RecordStore(std::size_t record_bytes, const VertexStoreOptions& options, MemoryBudget* budget,
                         std::string what)
    : record_bytes_(record_bytes), options_(options), budget_(budget), what_(std::move(what)) {
  assert(record_bytes_ > 0 && budget_ != nullptr);
  while ((record_bytes_ << (shift_ + 1)) <= options_.block_bytes && shift_ < 30) ++shift_;
  mask_ = (std::uint64_t{1} << shift_) - 1;
  block_bytes_ = record_bytes_ << shift_;
}

RecordStore::~RecordStore() {
  if (fd_ >= 0) ::close(fd_);
}

void RecordStore::fail(const std::string& what, int err) const {
  throw InputError(spill_path_ + ": " + what + " (spill file of " + what_ + "): " + std::strerror(err));
}

// Makes block `block` (the next one) the tail that append() writes into.
void RecordStore::startBlock(std::uint64_t block) {
  last_block_ = kNone;  // a slot may change hands below
  if (fd_ < 0) {
    if (budget_->bytes_left >= block_bytes_) {
      budget_->bytes_left -= block_bytes_;
      slots_.push_back(std::make_unique_for_overwrite<std::uint8_t[]>(block_bytes_));
      tail_data_ = slots_.back().get();
      tail_slot_ = static_cast<std::int32_t>(slots_.size() - 1);
      tail_block_ = block;
      if (options_.stats != nullptr) options_.stats->peak_memory_bytes += block_bytes_;
      return;
    }
    spill();  // writes every block so far, the old tail included
  } else if (tail_slot_ != kNoSlot) {
    // The full tail goes to the file and stays cached as the most recent
    // block: the next faces are likely to name it.
    writeBlock(tail_slot_, tail_block_);
    slot_of_block_[tail_block_] = tail_slot_;
    block_of_slot_[static_cast<std::size_t>(tail_slot_)] = tail_block_;
    linkFront(tail_slot_);
  }
  tail_slot_ = takeVictim();
  tail_data_ = slotData(tail_slot_);
  tail_block_ = block;
  assert(slot_of_block_.size() == block);
  slot_of_block_.push_back(kNoSlot);
}

void RecordStore::spill() {
  namespace fs = std::filesystem;
  const fs::path dir = options_.spill_dir.empty() ? fs::temp_directory_path() : fs::path(options_.spill_dir);
  std::error_code ec;
  const bool created = fs::create_directories(dir, ec);
  spill_path_ = (dir / ("tessera-" + what_ + "-" + std::to_string(::getpid()) + "-" +
                        std::to_string(nextSpillNumber()) + ".spill"))
                    .string();
  if (ec) {
    throw InputError(dir.string() + ": cannot create the directory for the spill file of " + what_ + ": " +
                     ec.message());
  }
  fd_ = ::open(spill_path_.c_str(), O_RDWR | O_CREAT | O_EXCL | O_CLOEXEC, 0600);
  const int open_errno = errno;
  if (fd_ >= 0) ::unlink(spill_path_.c_str());
  if (created) fs::remove(dir, ec);  // only when empty: another user's files stay
  if (fd_ < 0) fail("cannot create", open_errno);

  // Every block so far is full: write them, and keep them as the cache's
  // first entries, the oldest least recent.
  const std::size_t blocks = slots_.size();
  slot_of_block_.resize(blocks);
  block_of_slot_.assign(blocks, kNone);
  for (std::size_t b = 0; b < blocks; ++b) {
    const auto slot = static_cast<std::int32_t>(b);
    writeBlock(slot, b);
    slot_of_block_[b] = slot;
    block_of_slot_[b] = b;
  }
  // Free slots up to the minimum, least recent of all: used first.
  while (slots_.size() < kMinCacheBlocks) {
    slots_.push_back(std::make_unique_for_overwrite<std::uint8_t[]>(block_bytes_));
    block_of_slot_.push_back(kNone);
    if (options_.stats != nullptr) options_.stats->peak_memory_bytes += block_bytes_;
  }
  prev_.assign(slots_.size(), kNoSlot);
  next_.assign(slots_.size(), kNoSlot);
  for (std::size_t s = 0; s < slots_.size(); ++s) {
    if (block_of_slot_[s] != kNone) linkFront(static_cast<std::int32_t>(s));
  }
  for (std::size_t s = 0; s < slots_.size(); ++s) {
    if (block_of_slot_[s] != kNone) continue;
    // Append at the tail of the list.
    const auto slot = static_cast<std::int32_t>(s);
    prev_[s] = lru_tail_;
    next_[s] = kNoSlot;
    if (lru_tail_ != kNoSlot) next_[static_cast<std::size_t>(lru_tail_)] = slot;
    lru_tail_ = slot;
    if (lru_head_ == kNoSlot) lru_head_ = slot;
  }
  tail_slot_ = kNoSlot;
}

void RecordStore::writeBlock(std::int32_t slot, std::uint64_t block) {
  const std::uint8_t* data = slotData(slot);
  std::size_t done = 0;
  const auto offset = static_cast<off_t>(block * block_bytes_);
  while (done < block_bytes_) {
    const ssize_t n = ::pwrite(fd_, data + done, block_bytes_ - done, offset + static_cast<off_t>(done));
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) fail("cannot write block " + std::to_string(block), n < 0 ? errno : ENOSPC);
    done += static_cast<std::size_t>(n);
  }
  if (options_.stats != nullptr) options_.stats->bytes_spilled += block_bytes_;
}

void RecordStore::readBlock(std::int32_t slot, std::uint64_t block) {
  std::uint8_t* data = slotData(slot);
  std::size_t done = 0;
  const auto offset = static_cast<off_t>(block * block_bytes_);
  while (done < block_bytes_) {
    const ssize_t n = ::pread(fd_, data + done, block_bytes_ - done, offset + static_cast<off_t>(done));
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) fail("cannot read block " + std::to_string(block), errno);
    if (n == 0) {
      throw InputError(spill_path_ + ": spill file of " + what_ + " ends inside block " + std::to_string(block) +
                       " (was it truncated?)");
    }
    done += static_cast<std::size_t>(n);
  }
  if (options_.stats != nullptr) ++options_.stats->block_reads;
}

void RecordStore::linkFront(std::int32_t slot) {
  const auto s = static_cast<std::size_t>(slot);
  prev_[s] = kNoSlot;
  next_[s] = lru_head_;
  if (lru_head_ != kNoSlot) prev_[static_cast<std::size_t>(lru_head_)] = slot;
  lru_head_ = slot;
  if (lru_tail_ == kNoSlot) lru_tail_ = slot;
}

void RecordStore::unlink(std::int32_t slot) {
  const auto s = static_cast<std::size_t>(slot);
  if (prev_[s] != kNoSlot) {
    next_[static_cast<std::size_t>(prev_[s])] = next_[s];
  } else {
    lru_head_ = next_[s];
  }
  if (next_[s] != kNoSlot) {
    prev_[static_cast<std::size_t>(next_[s])] = prev_[s];
  } else {
    lru_tail_ = prev_[s];
  }
  prev_[s] = next_[s] = kNoSlot;
}

std::int32_t RecordStore::takeVictim() {
  const std::int32_t slot = lru_tail_;
  assert(slot != kNoSlot);
  unlink(slot);
  const std::uint64_t old = block_of_slot_[static_cast<std::size_t>(slot)];
  if (old != kNone) slot_of_block_[old] = kNoSlot;
  block_of_slot_[static_cast<std::size_t>(slot)] = kNone;
  return slot;
}

void RecordStore::locate(std::uint64_t block) {
  assert(block <= count_ >> shift_ || (count_ & mask_) == 0);
  last_block_ = block;
  if (fd_ < 0 || block == tail_block_) {
    last_data_ = fd_ < 0 ? slots_[block].get() : tail_data_;
    return;
  }
  if (options_.stats != nullptr) ++options_.stats->block_lookups;
  std::int32_t slot = slot_of_block_[block];
  if (slot == kNoSlot) {
    slot = takeVictim();
    readBlock(slot, block);
    slot_of_block_[block] = slot;
    block_of_slot_[static_cast<std::size_t>(slot)] = block;
  } else if (slot != lru_head_) {
    unlink(slot);
  } else {
    last_data_ = slotData(slot);
    return;
  }
  linkFront(slot);
  last_data_ = slotData(slot);
}

}  // namespace tessera
