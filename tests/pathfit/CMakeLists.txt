deflash_test(test_pathfit SOURCES nurbs_test.cpp contour_test.cpp path_test.cpp
  approximation_test.cpp surface_test.cpp iges_test.cpp evidence_test.cpp DEPENDS deflash::pathfit)
