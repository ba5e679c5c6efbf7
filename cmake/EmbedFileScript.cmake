# Writes INPUT as a C++ byte array named SYMBOL into OUTPUT (hex, so any content is safe).
file(READ ${INPUT} hex HEX)
string(REGEX REPLACE "([0-9a-f][0-9a-f])" "0x\\1," bytes "${hex}")
file(WRITE ${OUTPUT}
  "// Generated from ${INPUT}; do not edit.\n"
  "namespace eh::embedded { extern const char ${SYMBOL}[]; const char ${SYMBOL}[] = {${bytes} 0x00}; }\n")
