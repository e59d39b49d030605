#pragma once
// libbiosig's header, included the one way that keeps std::isfinite working, and an owner for
// its HDRTYPE. Private to reach_eeg (the reader and the writer).
#include <cmath>
#include <memory>

#include <biosig.h>
// biosig-dev.h defines isfinite() as a macro when <math.h> has not: it would break std::isfinite.
#ifdef isfinite
#undef isfinite
#endif

namespace reach::eeg::detail {

// destructHDR() closes the file (sclose) and frees every buffer, including the data block
// sread() allocates, so one deleter covers every path.
struct HdrDeleter {
  void operator()(HDRTYPE* h) const noexcept {
    if (h != nullptr) destructHDR(h);
  }
};
using HdrPtr = std::unique_ptr<HDRTYPE, HdrDeleter>;

}  // namespace reach::eeg::detail
