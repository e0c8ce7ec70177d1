// jemalloc's options, read at start-up by every executable linked through dlvins_use_jemalloc()
// (the CLI, benchmarks, pipeline and network tests). Dirty pages are kept for 1 s before they go
// back to the OS, so buffers freed by one frame are reused by the next without new page faults (a
// first-touch fault costs about 12 us per 4 KiB page on the reference machine). Not forever
// (dirty_decay_ms:-1, the setting before): jemalloc coalesces free dirty extents only when it
// purges them, and the estimator's ever-changing matrix sizes then kept mapping new ones; peak
// RSS grew by ~40 KB per frame (6,000-frame stereo simulation: 546 MB, 600 frames: 330 MB), and
// is flat with a decay (peak RSS 6,000 / 600 frames: 1.088 with 1 s, 1.112 with 10 s, 1.65 never).
// A frame takes 50 ms at 20 Hz, so its buffers are reused long before 1 s. Purged pages are
// released at once (muzzy_decay_ms:0): MADV_FREE'd pages would still count as resident. MALLOC_CONF in the environment still applies.
extern "C" {
extern const char* malloc_conf;
const char* malloc_conf = "dirty_decay_ms:1000,muzzy_decay_ms:0";
}
