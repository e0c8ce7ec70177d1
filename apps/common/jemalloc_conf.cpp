// jemalloc's options, read at start-up by every executable linked through dlvins_use_jemalloc()
// (the CLI, benchmarks, pipeline and network tests): never hand dirty pages back, so buffers freed
// by one frame are reused by the next without new page faults (a first-touch fault costs about
// 12 us per 4 KiB page on the reference machine). MALLOC_CONF in the environment still applies.
extern "C" {
extern const char* malloc_conf;
const char* malloc_conf = "dirty_decay_ms:-1,muzzy_decay_ms:-1";
}
