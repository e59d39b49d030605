#pragma once
// The study's analysis over what the service stored (it reads the database, not the
// simulator): sessions of real people, or experiments the server ran.
#include <filesystem>

#include "reach/study/report.hpp"

namespace reach::db {
class Store;
}

namespace reach::app {

// Every ended trial (hit, failed; aborted ones are kept and the analysis ignores them) with its
// metrics and steps, labelled by subject code; per subject the model its sessions used
// (accuracies, K, σ, d_m, v_cons) when they used one. Running trials are left out.
study::ReportInputs report_inputs_from_store(db::Store& store);

}  // namespace reach::app
