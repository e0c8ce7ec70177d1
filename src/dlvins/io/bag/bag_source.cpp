// Placeholder: the bag source lands in the next commit.
#include "dlvins/io/bag/bag_source.h"
