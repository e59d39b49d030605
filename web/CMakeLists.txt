# The browser client: `npm ci` into web/node_modules whenever package-lock.json
# changes (a stamp inside node_modules, so deleting node_modules reinstalls), then a strict
# TypeScript check and `vite build` into ${CMAKE_BINARY_DIR}/web, where `reach serve` finds it
# by default. Part of ALL, so `make build` produces it. Everything is bundled: no CDN at run time.
find_program(REACH_NODE node)
find_program(REACH_NPM npm)
if(NOT REACH_NODE OR NOT REACH_NPM)
  message(WARNING "web: node or npm not found, the browser client is not built (scripts/install-deps installs them)")
  return()
endif()

# Vite 7 needs Node 20.19 or newer: say so at configure time, not in the middle of a build.
execute_process(COMMAND ${REACH_NODE} --version OUTPUT_VARIABLE node_version OUTPUT_STRIP_TRAILING_WHITESPACE)
string(REGEX REPLACE "^v" "" node_version "${node_version}")
if(node_version VERSION_LESS 20.19)
  message(FATAL_ERROR "web: Node ${node_version} is too old for the browser client's build (Vite 7 needs 20.19+). "
                      "Install a newer Node.js, or configure with -DREACH_BUILD_WEB=OFF to build without the client.")
endif()

set(web_src ${CMAKE_CURRENT_SOURCE_DIR})
set(web_out ${CMAKE_BINARY_DIR}/web)
set(npm_stamp ${web_src}/node_modules/.reach-npm-ci.stamp)
set(REACH_WEB_OUT ${web_out} CACHE INTERNAL "built web client")

add_custom_command(
  OUTPUT ${npm_stamp}
  COMMAND ${REACH_NPM} ci --no-audit --no-fund --loglevel=error
  COMMAND ${CMAKE_COMMAND} -E touch ${npm_stamp}
  DEPENDS ${web_src}/package.json ${web_src}/package-lock.json
  WORKING_DIRECTORY ${web_src}
  COMMENT "web: npm ci (package-lock.json changed)"
  VERBATIM)

file(GLOB_RECURSE web_sources CONFIGURE_DEPENDS ${web_src}/src/*.ts ${web_src}/src/*.css)
add_custom_command(
  OUTPUT ${web_out}/index.html
  COMMAND ${REACH_NODE} node_modules/typescript/bin/tsc --noEmit -p tsconfig.json
  COMMAND ${REACH_NODE} node_modules/vite/bin/vite.js build --outDir ${web_out} --emptyOutDir --logLevel warn
  DEPENDS ${npm_stamp} ${web_sources} ${web_src}/index.html ${web_src}/vite.config.ts ${web_src}/tsconfig.json
  WORKING_DIRECTORY ${web_src}
  COMMENT "web: tsc --noEmit and vite build -> ${web_out}"
  VERBATIM)

add_custom_target(reach_web ALL DEPENDS ${web_out}/index.html)
