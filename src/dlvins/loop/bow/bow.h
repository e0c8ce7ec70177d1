#pragma once
/// \file
/// The BRIEF bag-of-words path of loop closure (VINS-Fusion's, with our own descriptor pattern,
/// vocabulary and database): BriefExtractor, Vocabulary, BowDatabase.

#include "dlvins/loop/bow/bow_database.h"
#include "dlvins/loop/bow/bow_vector.h"
#include "dlvins/loop/bow/brief_descriptor.h"
#include "dlvins/loop/bow/brief_extractor.h"
#include "dlvins/loop/bow/vocabulary.h"
