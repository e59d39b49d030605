// `reach eval`: offline evaluation of a decoder on the shared real-EEG data set.
#include <cmath>
#include <cstdlib>
#include <iostream>
#include <memory>
#include <sstream>
#include <unistd.h>

#include <CLI/CLI.hpp>

#include "cli_parse.hpp"
#include "commands.hpp"
#include "reach/core/errors.hpp"
#include "reach/eval/offline_eval.hpp"

namespace reach::app {
namespace {

struct EvalArgs {
  std::string dataset, protocol = "plain", subjects, method, window, offset, offset_from, harmonics, frequencies,
      classes, bandpass, highpass, notch, filtering, filter_scope;
  std::string mat_variable, mat_axes, mat_frequencies, mat_channels, srate, onset_sample;
  int threads = 0;
  bool json = false, drop_duplicates = false, quiet = false;
};

std::string default_dataset() {
  const char* env = std::getenv("REACH_DATA_DIR");
  return std::string(env && *env ? env : "../shared/data") + "/ssvep-exo-kalunga2016";
}

int run(const EvalArgs& a) {
  const std::string dataset = a.dataset.empty() ? default_dataset() : a.dataset;
  eval::EvalOptions o;
  if (a.protocol == "lin2007") o = eval::lin2007_protocol(dataset);
  else if (a.protocol == "plain") o = eval::plain_protocol(dataset);
  else throw InvalidArgument("--protocol", "'" + a.protocol + "'", "plain | lin2007");
  // Explicit options override the protocol preset.
  if (!a.subjects.empty()) o.subjects = split_list(a.subjects);
  if (!a.method.empty()) o.method = eval::parse_method(a.method);
  if (!a.window.empty()) o.window_s = parse_number("--window", a.window, "a number of seconds");
  if (!a.offset.empty()) o.offset_s = parse_number("--offset", a.offset, "a number of seconds");
  if (!a.offset_from.empty()) o.offset_from = eval::parse_offset_from(a.offset_from);
  if (!a.harmonics.empty()) {
    o.n_harmonics = parse_integer("--harmonics", a.harmonics);
    o.allow_aliased_harmonics = a.protocol == "lin2007";
  }
  if (!a.frequencies.empty()) o.frequencies = eval::parse_frequency_set(a.frequencies);
  if (!a.classes.empty()) o.classes = split_list(a.classes);
  if (!a.bandpass.empty()) o.bandpass = eval::parse_band("--bandpass", a.bandpass);
  if (!a.highpass.empty()) o.highpass = eval::parse_cutoff("--highpass", a.highpass);
  if (!a.notch.empty()) o.notch = eval::parse_notch("--notch", a.notch);
  if (!a.filtering.empty()) o.filtering = eval::parse_filtering(a.filtering);
  if (!a.filter_scope.empty()) o.filter_scope = eval::parse_filter_scope(a.filter_scope);
  if (!a.mat_variable.empty()) o.mat.variable = a.mat_variable;
  if (!a.mat_axes.empty()) o.mat.axes = a.mat_axes;
  if (!a.mat_frequencies.empty())
    o.mat.frequencies_hz = parse_number_list("--mat-frequencies", a.mat_frequencies, "frequencies in Hz, e.g. 8,9,10");
  for (const auto& c : split_list(a.mat_channels))
    o.mat.channels.push_back(parse_integer("--mat-channels", c));
  if (!a.srate.empty()) o.mat.srate_hz = parse_number("--srate", a.srate);
  if (!a.onset_sample.empty()) o.mat.onset_sample = parse_integer("--onset-sample", a.onset_sample);
  o.drop_duplicates = a.drop_duplicates;
  o.threads = a.threads;
  const bool show_progress = !a.quiet && isatty(STDERR_FILENO);
  if (!a.quiet)
    o.progress = [show_progress](int done, int total, const std::string& subject) {
      if (show_progress)
        std::cerr << "\reval: " << done << "/" << total << " subjects (S" << subject << " done)" << std::flush;
      else
        std::cerr << "eval: " << done << "/" << total << " subjects (S" << subject << " done)\n";
      if (show_progress && done == total) std::cerr << "\n";
    };
  const eval::EvalResult r = eval::evaluate(o);
  std::cout << (a.json ? eval::to_json(r) + "\n" : eval::to_table(r));
  return 0;
}

}  // namespace

Runner add_eval_command(CLI::App& app) {
  auto args = std::make_shared<EvalArgs>();
  CLI::App* cmd = app.add_subcommand("eval", "Offline evaluation of a decoder on the shared real-EEG data set");
  cmd->add_option("--dataset", args->dataset,
                  "Data set folder in the shared layout (default $REACH_DATA_DIR/ssvep-exo-kalunga2016), or a .mat "
                  "epoch tensor (then --mat-*, --srate and --onset-sample describe it)");
  cmd->add_option("--protocol", args->protocol,
                  "Preset the other options: plain (5 harmonics, 6-90 Hz band-pass + notch, cue + 2 s, 2 s) or "
                  "lin2007 (the authors' CCA protocol behind the published accuracies)")
      ->capture_default_str();
  cmd->add_option("--subjects", args->subjects, "Comma-separated subject ids, e.g. 01,02 (default all)");
  cmd->add_option("--method", args->method, "cca | fbcca | trca | etrca");
  cmd->add_option("--window", args->window, "Window length in seconds");
  cmd->add_option("--offset", args->offset, "Window start after the marker, in seconds");
  cmd->add_option("--offset-from", args->offset_from, "cue | label (the Label marker, label_to_cue_s before the cue)");
  cmd->add_option("--harmonics", args->harmonics, "Number of sin/cos reference pairs (fundamental included)");
  cmd->add_option("--frequencies", args->frequencies, "nominal | measured (LED frequencies of trials.csv)");
  cmd->add_option("--classes", args->classes, "Comma-separated class labels, e.g. 13Hz,17Hz,21Hz");
  cmd->add_option("--bandpass", args->bandpass, "LO-HI[:ORDER] Butterworth band-pass, or off");
  cmd->add_option("--highpass", args->highpass, "HZ[:ORDER] Butterworth high-pass, or off");
  cmd->add_option("--notch", args->notch, "HZ[:Q] IIR notch, or off");
  cmd->add_option("--filtering", args->filtering, "zero-phase | causal");
  cmd->add_option("--filter-scope", args->filter_scope, "session (filter each continuous recording) | epoch (each window)");
  cmd->add_option("--mat-variable", args->mat_variable, ".mat data set: the 4-D variable (default data)");
  cmd->add_option("--mat-axes", args->mat_axes,
                  ".mat data set: axis order, e.g. channels,samples,targets,blocks (Tsinghua benchmark, the default)");
  cmd->add_option("--mat-frequencies", args->mat_frequencies, ".mat data set: stimulus frequency of each target, Hz");
  cmd->add_option("--mat-channels", args->mat_channels, ".mat data set: 1-based channel numbers to keep");
  cmd->add_option("--srate", args->srate, ".mat data set: sampling rate, Hz");
  cmd->add_option("--onset-sample", args->onset_sample, ".mat data set: stimulation onset in each epoch, samples");
  cmd->add_flag("--drop-duplicates", args->drop_duplicates, "Leave out sessions flagged as duplicate data");
  cmd->add_option("--threads", args->threads, "Worker threads (default: one per core)");
  cmd->add_flag("--json", args->json, "Print one JSON object instead of a table");
  cmd->add_flag("--quiet", args->quiet, "No progress on stderr");
  return [args] { return run(*args); };
}

}  // namespace reach::app
