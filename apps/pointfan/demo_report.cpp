#include "apps/pointfan/demo_report.h"

namespace pf::cli {

namespace fs = std::filesystem;

nlohmann::json demoPipelineJson(const Pipeline& pipeline, const DemoRecord& record) {
  nlohmann::json steps = nlohmann::json::array();
  for (const auto& s : pipeline.steps())
    steps.push_back({{"step", s.name},
                     {"command", s.commandLine()},
                     {"status", s.result.describe()},
                     {"seconds", s.result.wallSeconds}});
  nlohmann::json j = {{"pipeline", steps}, {"registration_errors", record.registration}};
  // Absolute: the page may be rebuilt from another folder (pointfan report DIR --out OUT).
  for (const auto& [key, path] :
       {std::pair{"reference", &record.reference}, std::pair{"sweep", &record.sweep},
        std::pair{"figures", &record.figures}})
    if (!path->empty()) j[key] = fs::absolute(*path).lexically_normal().string();
  return j;
}

}  // namespace pf::cli
