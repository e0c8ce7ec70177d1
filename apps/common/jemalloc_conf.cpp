// jemalloc's options, read at start-up by every executable linked through dlvins_use_jemalloc()
// (the CLI, benchmarks, pipeline and network tests). Dirty pages are kept for 10 s before they go
// back to the OS, so buffers freed by one frame are reused by the next without new page faults (a
// first-touch fault costs about 12 us per 4 KiB page on the reference machine). Not forever
// (dirty_decay_ms:-1, the setting before): jemalloc coalesces free dirty extents only when it
// purges them, and the estimator's ever-changing matrix sizes then kept mapping new ones; peak
// RSS grew by ~40 KB per frame (6,000-frame stereo simulation: 546 MB, 600 frames: 330 MB), and
// is flat with a decay (peak RSS 6,000 / 600 frames: 1.088 with 1 s, 1.112 with 10 s, 1.65 never).
// Not 1 s either: jemalloc purges along a decay curve, so some pages go well before the window
// ends, and the front-end pays for it (real clip, threaded stereo gftt_lk, quiet machine, two runs
// each: 53-54 frames/s with 1 s, 59 with 10 s, 63 with 30 s, 59-62 never; GFTT 7.7 / 5.8 / 4.7 /
// 4.9 ms). Purged pages are released at once (muzzy_decay_ms:0): MADV_FREE'd pages would still
// count as resident. MALLOC_CONF in the environment still applies.
extern "C" {
extern const char* malloc_conf;
const char* malloc_conf = "dirty_decay_ms:10000,muzzy_decay_ms:0";
}
