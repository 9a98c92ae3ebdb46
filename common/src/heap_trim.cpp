#include "panoptes/common/heap_trim.hpp"

#include <malloc.h>

namespace panoptes {

bool trimFreedHeap() { return malloc_trim(0) == 1; }

}  // namespace panoptes
