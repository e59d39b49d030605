#include "reach/core/errors.hpp"

namespace reach {

InvalidArgument::InvalidArgument(std::string_view param, std::string_view got, std::string_view allowed)
    : InvalidArgument("core.invalid_argument", param, got, allowed) {}

InvalidArgument::InvalidArgument(std::string code, std::string_view param, std::string_view got,
                                 std::string_view allowed)
    : Error(std::move(code), std::string(param) + " = " + std::string(got) + " is not allowed (expected " +
                                 std::string(allowed) + ")"),
      param_(param), got_(got), allowed_(allowed) {}

}  // namespace reach
