# The dashboard end to end in Debian's headless Chromium (dashboard_e2e.mjs, label integration):
# a real server and workers, a tiny sweep, every figure read from the page. Needs Node.js,
# web/node_modules (npm ci, done by scripts/test) and /usr/bin/chromium (scripts/install-deps);
# without the last two it reports itself skipped. Screenshots go to var/dashboard/.
find_program(JAMFLOW_NODE NAMES node nodejs)
if(JAMFLOW_NODE AND TARGET jamflow-server AND TARGET jamflow-worker)
  add_test(NAME Dashboard.EndToEndInChromium
           COMMAND ${JAMFLOW_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/dashboard_e2e.mjs
                   --server $<TARGET_FILE:jamflow-server> --worker $<TARGET_FILE:jamflow-worker>
                   --web ${PROJECT_SOURCE_DIR}/web --out ${PROJECT_SOURCE_DIR}/var/dashboard)
  set_tests_properties(Dashboard.EndToEndInChromium PROPERTIES LABELS integration SKIP_RETURN_CODE 77 TIMEOUT 600)
endif()
