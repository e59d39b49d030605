// What both written formats share: the output file, units, subfields and event order.
#include <algorithm>
#include <cerrno>
#include <cstring>
#include <system_error>

#include "biosig_writing.hpp"
#include "reach/core/errors.hpp"

namespace fs = std::filesystem;

namespace reach::eeg::writing {

Unit unit_of(const std::string& unit) {
  if (unit == "uV") return {"uV", 4256 + 19};
  if (unit == "mV") return {"mV", 4256 + 18};
  if (unit == "V") return {"V", 4256};
  throw InvalidArgument("EegFileOptions::physical_unit", quoted(unit), "uV | mV | V");
}

std::string subfield(const std::string& s) {
  if (s.empty()) return "X";
  std::string out = s;
  std::replace(out.begin(), out.end(), ' ', '_');
  return out;
}

std::vector<Event> sorted_events(const Recording& rec) {
  std::vector<Event> ev = rec.events;
  std::stable_sort(ev.begin(), ev.end(), [](const Event& a, const Event& b) { return a.sample < b.sample; });
  return ev;
}

Output::Output(const fs::path& final_path) : final_(final_path), part_(final_path.string() + ".part") {
  f_ = std::fopen(part_.c_str(), "wb");
  if (f_ == nullptr) fail("cannot create " + part_.string(), errno);
}

Output::~Output() {
  if (f_ != nullptr) std::fclose(f_);
  if (!done_) {
    std::error_code ec;
    fs::remove(part_, ec);
  }
}

void Output::write(const std::vector<unsigned char>& b) {
  if (b.empty()) return;
  if (std::fwrite(b.data(), 1, b.size(), f_) != b.size()) fail("cannot write " + part_.string(), errno);
}

void Output::commit() {
  const int closed = std::fclose(f_);
  f_ = nullptr;
  if (closed != 0) fail("cannot write " + part_.string(), errno);
  std::error_code ec;
  fs::rename(part_, final_, ec);
  if (ec) throw DataError("write_failed", final_.string() + ": cannot rename " + part_.string() + " to it: " + ec.message());
  done_ = true;
}

void Output::fail(const std::string& what, int err) const {
  throw DataError("write_failed", final_.string() + ": " + what + ": " + std::strerror(err != 0 ? err : EIO));
}

}  // namespace reach::eeg::writing
