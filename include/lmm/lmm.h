// lmm: learned motion matching runtime. One include for the whole public API.
#pragma once

#include "lmm/allocator.h"
#include "lmm/character.h"
#include "lmm/controller.h"
#include "lmm/decompress.h"
#include "lmm/inertialize.h"
#include "lmm/kernel_path.h"
#include "lmm/matching.h"
#include "lmm/model.h"
#include "lmm/pose.h"
#include "lmm/reference.h"
#include "lmm/search.h"
#include "lmm/span.h"
#include "lmm/status.h"
#include "lmm/version.h"
#include "lmm/workspace.h"
