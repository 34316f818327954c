/* valgrind_hwy.c - LD_PRELOAD shim for every valgrind run (pipelines/vg.sh). libhwy
 * (Highway, pulled in by libjxl through libavcodec, which OpenCV and OpenImageIO load)
 * measures its timer with RDTSCP in a static initializer; valgrind 3.19 cannot decode that instruction and kills
 * the program before main. This returns the timer resolution instead (the value only tunes
 * Highway's own benchmarks); nothing of the project runs through it. */
#include <stdint.h>
uint64_t _ZN3hwy8platform15TimerResolutionEv(void) { return 1; }
