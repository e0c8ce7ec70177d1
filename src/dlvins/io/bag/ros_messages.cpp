// Placeholder: the codecs land in the next commit.
#include "dlvins/io/bag/ros_messages.h"
