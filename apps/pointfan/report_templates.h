#pragma once
// The report's page template, embedded in the program at build time
// (apps/pointfan/templates/embed.cmake writes report_templates.cpp from
// apps/pointfan/templates/report.html.mustache). Embedded rather than looked up at run time:
// the build tree, an installed program and a copied binary then all find the same template,
// with no path to configure and no template that can go missing or be of another version.

#include <string_view>

namespace pf::cli {

/// The text of templates/report.html.mustache.
std::string_view reportPageTemplate();

}  // namespace pf::cli
