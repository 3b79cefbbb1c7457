# MCAP writer, reader and recovery; the file layout is also checked byte by byte, independently of the reader.
deflash_test(test_mcap
  SOURCES mcap_test.cpp
  DEPENDS deflash::mcap deflash::test_support
  LABELS mcap)
