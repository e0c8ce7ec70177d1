// jemalloc's options for test binaries that run whole pipelines or networks, as the CLI sets them
// (apps/dlvins/main.cpp): never hand dirty pages back, so buffers freed by one frame are reused by
// the next without new page faults. MALLOC_CONF in the environment still applies.
extern "C" {
extern const char* malloc_conf;
const char* malloc_conf = "dirty_decay_ms:-1,muzzy_decay_ms:-1";
}
