# cell-view: the HTTP side in-process (quick), and once the page in headless Chromium against a cell.
if(TARGET deflash_cell_view)
  deflash_test(test_cell_view SOURCES cell_view_test.cpp DEPENDS deflash_cell_view deflash::test_support)
  if(TARGET deflash_cell_harness)
    deflash_test(test_cell_view_browser SOURCES browser_test.cpp
      DEPENDS deflash_cell_view deflash_cell_harness opencv_core opencv_imgcodecs
      LABELS cell TIMEOUT 300)
    add_dependencies(test_cell_view_browser deflash-cell-view)
  endif()
endif()
