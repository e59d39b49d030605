#include "reach/eeg/montage_source.hpp"

#include <algorithm>

#include "reach/core/errors.hpp"

namespace reach::eeg {
namespace {

Eigen::Index row_of(const SourceInfo& info, const std::string& name, const char* field) {
  const auto& names = info.channel_names;
  const auto it = std::find(names.begin(), names.end(), name);
  if (it == names.end()) {
    std::string all;
    for (const auto& n : names) all += (all.empty() ? "" : ", ") + n;
    throw InvalidArgument(field, "'" + name + "'", "a channel of " + info.name + " (" + all + ")");
  }
  return static_cast<Eigen::Index>(it - names.begin());
}

}  // namespace

MontageSource::MontageSource(std::unique_ptr<Source> inner, const Montage& montage)
    : inner_(std::move(inner)), average_(montage.average_reference) {
  const SourceInfo& in = inner_->info();
  if (montage.average_reference && !montage.reference.empty())
    throw InvalidArgument("reference", "channels and the average", "one reference");
  info_ = in;
  info_.channel_names.clear();
  const std::vector<std::string>& wanted = montage.channels.empty() ? in.channel_names : montage.channels;
  for (const auto& name : wanted) {
    rows_.push_back(row_of(in, name, "channels"));
    info_.channel_names.push_back(name);
  }
  for (const auto& name : montage.reference) reference_rows_.push_back(row_of(in, name, "reference"));
  std::string ref = average_ ? "average" : "";
  for (const auto& name : montage.reference) ref += (ref.empty() ? "" : "+") + name;
  if (!ref.empty()) info_.name += " (reference " + ref + ")";
}

std::optional<Chunk> MontageSource::read(std::int64_t max_samples) {
  auto c = inner_->read(max_samples);
  if (!c) return c;
  Eigen::MatrixXf out(static_cast<Eigen::Index>(rows_.size()), c->data.cols());
  for (std::size_t i = 0; i < rows_.size(); ++i) out.row(static_cast<Eigen::Index>(i)) = c->data.row(rows_[i]);
  if (!reference_rows_.empty()) {
    Eigen::RowVectorXf ref = Eigen::RowVectorXf::Zero(c->data.cols());
    for (const auto r : reference_rows_) ref += c->data.row(r);
    ref /= static_cast<float>(reference_rows_.size());
    out.rowwise() -= ref;
  } else if (average_) {
    const Eigen::RowVectorXf mean = out.colwise().mean();
    out.rowwise() -= mean;
  }
  c->data = std::move(out);
  return c;
}

}  // namespace reach::eeg
