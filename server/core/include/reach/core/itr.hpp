#pragma once
// Information transfer rate (Wolpaw et al. 2002), for reports.

namespace reach::core {

// Bits per selection: log2 N + P log2 P + (1 − P) log2((1 − P)/(N − 1)).
// Accuracy at or below chance (1/N) carries no information: 0.
double itr_bits_per_trial(int n_classes, double accuracy);

// Bits per minute, for a selection every trial_s seconds (window plus any gaze shift).
double itr_bits_per_min(int n_classes, double accuracy, double trial_s);

}  // namespace reach::core
