// The data records of a written GDF/EDF/BDF file: the sampling rate as an exact fraction and the
// record length that gives it back to readers.
#include <cmath>
#include <numeric>
#include <string>
#include <vector>

#include "biosig_writing.hpp"
#include "reach/core/errors.hpp"

namespace reach::eeg::writing {

Rate rational_rate(double srate) {
  if (!(std::isfinite(srate) && srate > 0.0))
    throw InvalidArgument("recording srate_hz", detail::to_text(srate), "> 0 and finite");
  u64 q = 1;
  for (int k = 0; k <= 6; ++k, q *= 10) {
    const double scaled = srate * static_cast<double>(q);
    if (scaled > 1e15) break;
    const double r = std::round(scaled);
    if (r >= 1.0 && r / static_cast<double>(q) == srate) {
      const u64 p = static_cast<u64>(r);
      const u64 g = std::gcd(p, q);
      return {p / g, q / g};
    }
  }
  throw InvalidArgument("recording srate_hz", detail::to_text(srate),
                        "a rate in Hz with at most 6 decimals, below 10^9 (the record duration must be exact)");
}

Decimal decimal(u128 num, u128 den, int max_decimals) {
  u128 ip = num / den, rem = num % den;
  std::string frac;
  while (rem != 0 && static_cast<int>(frac.size()) < max_decimals) {
    rem *= 10;
    frac.push_back(static_cast<char>('0' + static_cast<int>(rem / den)));
    rem %= den;
  }
  const bool exact = rem == 0;
  if (!exact) {  // round up: the decimal is >= num / den
    int k = static_cast<int>(frac.size()) - 1;
    for (; k >= 0; --k) {
      if (frac[static_cast<std::size_t>(k)] == '9') {
        frac[static_cast<std::size_t>(k)] = '0';
      } else {
        ++frac[static_cast<std::size_t>(k)];
        break;
      }
    }
    if (k < 0) ++ip;
  }
  while (!frac.empty() && frac.back() == '0') frac.pop_back();
  std::string ints;
  do {
    ints.insert(ints.begin(), static_cast<char>('0' + static_cast<int>(ip % 10)));
    ip /= 10;
  } while (ip != 0);
  return {frac.empty() ? ints : ints + "." + frac, exact};
}

namespace {

std::vector<u64> divisors_descending(u64 n) {
  std::vector<u64> small, large;
  for (u64 i = 1; i * i <= n; ++i)
    if (n % i == 0) {
      small.push_back(i);
      if (i != n / i) large.push_back(n / i);
    }
  std::vector<u64> out(large.begin(), large.end());  // large is descending already
  out.insert(out.end(), small.rbegin(), small.rend());
  return out;
}

// How well a record of d samples lasting num / den seconds gives the rate back to a reader that
// divides the samples per record by the duration (libbiosig, MNE: 205 samples in 0.82 s at
// 250 Hz give 250.00000000000003). 2: the duration is a binary fraction (exact as a double, so
// any such formula is exact); 1: it is not, but both d / (num / den) and d x den / num come out
// as the rate; 0: neither.
int rate_exactness(u64 d, u128 num, u128 den, double srate) {  // num, den < 2^64 here
  const u64 g = std::gcd(static_cast<u64>(num), static_cast<u64>(den));
  const u64 n = static_cast<u64>(num) / g, q = static_cast<u64>(den) / g;
  if ((q & (q - 1)) == 0) return 2;
  const double dd = static_cast<double>(d), dn = static_cast<double>(n), dq = static_cast<double>(q);
  return dd / (dn / dq) == srate && dd * dq / dn == srate ? 1 : 0;
}

void use(Layout& l, u64 n, u64 spr, u64 n_rec, const std::string& text) {
  l.pub.samples_per_record = static_cast<std::int64_t>(spr);
  l.pub.n_records = static_cast<std::int64_t>(n_rec);
  l.pub.padded_samples = static_cast<std::int64_t>(spr * n_rec - n);
  l.pub.record_duration = text;
}

// EDF/BDF: a divisor of at least 0.1 s and at most 1 s whose duration is written exactly in 8
// characters, a binary fraction of a second if one is, else one that gives the rate back; else
// whole seconds (k s hold k x P / Q samples), the last record padded.
Layout edf_layout(const Recording& rec, const Rate& r, u64 n, const std::vector<u64>& divisors) {
  Layout l;
  for (const int need : {2, 1})
    for (u64 d : divisors) {
      const u128 num = static_cast<u128>(d) * r.q;
      if (num > r.p) continue;    // > 1 s
      if (num * 10 < r.p) break;  // < 0.1 s: the rest are shorter
      const Decimal dur = decimal(num, r.p, 7);
      if (dur.exact && dur.text.size() <= 8 && rate_exactness(d, num, r.p, rec.srate_hz) >= need &&
          n / d <= 99999999) {
        use(l, n, d, n / d, dur.text);
        return l;
      }
    }
  const u64 k = r.q / std::gcd(r.p, r.q);
  const u64 spr = k * r.p / r.q;
  const u64 n_rec = (n + spr - 1) / spr;
  if (n_rec > 99999999 || k > 99999999)
    throw InvalidArgument("recording samples", std::to_string(n), "at most 99999999 data records (EDF/BDF)");
  use(l, n, spr, n_rec, std::to_string(k));
  return l;
}

// GDF: the longest record of at most 1 s that divides the data and lasts a binary fraction of a
// second; else one that still gives the rate back exactly; else the longest (SPR = 1 at worst).
Layout gdf_layout(const Recording& rec, const Rate& r, u64 n, const std::vector<u64>& divisors) {
  Layout l;
  for (const int need : {2, 1, 0})
    for (u64 d : divisors) {
      const u128 num = static_cast<u128>(d) * r.q;
      if (d > 1 && num > r.p) continue;  // longer than 1 s
      if (rate_exactness(d, num, r.p, rec.srate_hz) < need) continue;
      const u128 g = std::gcd(static_cast<u64>(num), r.p);
      l.dur_num = static_cast<u64>(num / g);
      l.dur_den = r.p / static_cast<u64>(g);
      if (l.dur_num > 0xFFFFFFFFULL || l.dur_den > 0xFFFFFFFFULL)
        throw InvalidArgument("recording srate_hz", detail::to_text(rec.srate_hz),
                              "a rate whose record duration fits GDF's two 32-bit integers");
      use(l, n, d, n / d, std::to_string(l.dur_num) + "/" + std::to_string(l.dur_den));
      return l;
    }
  return edf_layout(rec, r, n, divisors);  // not reached: d = 1 passes at need 0
}

}  // namespace

Layout layout_of(const Recording& rec, EegFileFormat format) {
  const Rate r = rational_rate(rec.srate_hz);
  if (rec.n_samples() < 1) throw InvalidArgument("recording samples", "0", "at least 1");
  const auto n = static_cast<u64>(rec.n_samples());
  const std::vector<u64> divisors = divisors_descending(n);
  if (format == EegFileFormat::gdf) return gdf_layout(rec, r, n, divisors);
  return edf_layout(rec, r, n, divisors);
}

}  // namespace reach::eeg::writing
