# C++ declarations of csvtext.py, which setup.py compiles with Cython (pure-Python mode: the .py
# file runs unchanged where it is not compiled).

cdef extern from "<charconv>" namespace "std" nogil:
    cdef enum class chars_format:
        general
    cdef struct to_chars_result:
        char* ptr
    to_chars_result to_chars(char* first, char* last, double value, chars_format fmt, int precision)


cpdef str _formatted(const double[:, ::1] table)  # const: read-only arrays too
