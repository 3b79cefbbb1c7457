deflash_test(test_verify SOURCES grinding_test.cpp verify_test.cpp
  DEPENDS deflash::verify deflash::synthetic deflash::test_support nlohmann_json::nlohmann_json TIMEOUT 300)
