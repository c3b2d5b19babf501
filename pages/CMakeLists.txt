# Pages: self-contained HTML figures of replays and reports, and PNG/SVG exports of them.
# The plotting library is Vega-Lite (on Vega, drawn by vega-embed), installed from the npm
# registry by `npm ci --prefix web` (scripts/bootstrap runs it) and embedded in the binary, so
# that every page works offline.
set(SAA_WEB_MODULES "${PROJECT_SOURCE_DIR}/web/node_modules" CACHE PATH "node_modules holding vega, vega-lite and vega-embed")
set(_saa_web_bundles "")
set(_saa_web_versions "")
foreach(_pkg vega vega-lite vega-embed)
  set(_bundle "${SAA_WEB_MODULES}/${_pkg}/build/${_pkg}.min.js")
  if(NOT EXISTS "${_bundle}")
    message(FATAL_ERROR "saa: ${_bundle} is missing: install the page library with `npm ci --prefix web` "
                        "(scripts/bootstrap does), or point SAA_WEB_MODULES at a node_modules that holds it")
  endif()
  file(READ "${SAA_WEB_MODULES}/${_pkg}/package.json" _manifest)
  string(JSON _version GET "${_manifest}" version)
  string(MAKE_C_IDENTIFIER "${_pkg}" _id)
  string(TOUPPER "${_id}" _ID)
  list(APPEND _saa_web_bundles "${_bundle}")
  list(APPEND _saa_web_versions "SAA_${_ID}_JS=\"${_bundle}\"" "SAA_${_ID}_VERSION=\"${_version}\"")
endforeach()
message(STATUS "saa: pages inline Vega-Lite from ${SAA_WEB_MODULES}")

add_library(saa_pages assets.cc flight.cc page.cc report_page.cc sweep_page.cc export.cc)
add_library(saa::pages ALIAS saa_pages)
target_link_libraries(saa_pages PUBLIC saa::reports saa::engine nlohmann_json::nlohmann_json
  PRIVATE saa::runner saa::sampler OpenSSL::Crypto $<BUILD_INTERFACE:saa_warnings>)
target_compile_definitions(saa_pages PRIVATE ${_saa_web_versions})
# The bundles are assembled into assets.cc (.incbin): rebuild it when they change.
set_source_files_properties(assets.cc PROPERTIES OBJECT_DEPENDS "${_saa_web_bundles}")
