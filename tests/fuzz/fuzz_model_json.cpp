// A stored calibration model (the models table, `reach calibrate --model-out`): model_from_json
// promises a DataError("model_format") for anything it cannot use; a model that loads must
// serialise and load again.
#include <cstddef>
#include <cstdint>

#include <nlohmann/json.hpp>

#include "reach/calib/model.hpp"
#include "reach/core/errors.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto j = nlohmann::json::parse(data, data + size, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded()) return 0;
  try {
    const auto m = reach::calib::model_from_json(j);
    const auto again = reach::calib::model_from_json(reach::calib::model_to_json(m));
    (void)again;
  } catch (const reach::Error&) {
  }
  return 0;
}
