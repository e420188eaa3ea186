/*
** tests/under_sanitizer.h -- UNDER_SANITIZER: 1 in a build with AddressSanitizer,
** ThreadSanitizer or UBSan (gcc or clang), else 0. Suites that run whole scenes
** use smaller ones there (about 10x slower) and check their assertions, not the
** documents' figures.
*/
#ifndef TESTS_UNDER_SANITIZER_H
#define TESTS_UNDER_SANITIZER_H

#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
#define UNDER_SANITIZER 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer) || __has_feature(undefined_behavior_sanitizer)
#define UNDER_SANITIZER 1
#endif
#endif
#ifndef UNDER_SANITIZER
#define UNDER_SANITIZER 0
#endif

#endif
