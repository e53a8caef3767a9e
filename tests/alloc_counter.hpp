#pragma once
// Counting replacements of every global operator new/delete form live in
// tests/test_alloc_counter.cpp (one definition per executable); tests that prove
// "no heap allocation" read the counter before and after the code under test.
namespace magcal::test {
/// Number of global operator new calls (all forms) so far in this process.
long allocation_count();
}  // namespace magcal::test
