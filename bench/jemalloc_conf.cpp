// Linked into every benchmark when jemalloc is found: its options as the CLI sets them (keep freed
// pages instead of returning them, so large buffers are reused without new page faults).
extern "C" {
extern const char* malloc_conf;
const char* malloc_conf = "dirty_decay_ms:-1,muzzy_decay_ms:-1";
}
