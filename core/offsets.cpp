#include "core/offsets.h"

namespace rttloc::core {

std::string OffsetKeyText(const OffsetKey& key) {
  return key.oui.ToString() + " " + std::string(SubBandName(key.band)) + " " +
         std::string(RangingModeName(key.mode));
}

OffsetTable::OffsetTable(const std::vector<OffsetEntry>& entries) {
  for (const OffsetEntry& entry : entries) offsets_[entry.key] = entry.offset_m;
}

std::optional<double> OffsetTable::Find(const OffsetKey& key) const {
  auto it = offsets_.find(key);
  if (it == offsets_.end()) return std::nullopt;
  return it->second;
}

std::vector<OffsetEntry> OffsetTable::Entries() const {
  std::vector<OffsetEntry> entries;
  entries.reserve(offsets_.size());
  for (const auto& [key, offset_m] : offsets_) entries.push_back({key, offset_m});
  return entries;
}

}  // namespace rttloc::core
