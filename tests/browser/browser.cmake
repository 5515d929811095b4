# The web page in a real browser (issue 7): node + playwright-core drive Debian's chromium headless against a
# `snowsph serve` that run.mjs starts itself (loopback, free port, temp data dir). `make test` installs
# chromium/nodejs/npm (.ci/deps browser) and playwright-core (npm ci in tests/browser) first; a bare `ctest`
# without them reports the test as skipped (exit 77). Screenshots go to <build>/screenshots.
find_program(SNOWSPH_NODE node)
if(SNOWSPH_NODE)
  add_test(NAME browser.web_page
           COMMAND ${SNOWSPH_NODE} ${CMAKE_CURRENT_LIST_DIR}/run.mjs
                   --snowsph $<TARGET_FILE:snowsph> --web ${PROJECT_SOURCE_DIR}/web
                   --scenes ${PROJECT_SOURCE_DIR}/scenes --shots ${CMAKE_BINARY_DIR}/screenshots)
  set_tests_properties(browser.web_page PROPERTIES TIMEOUT 300 SKIP_RETURN_CODE 77 PROCESSORS 2 LABELS browser)
else()
  message(STATUS "node not found: the browser test (tests/browser) is not added; `make test` installs node")
endif()
