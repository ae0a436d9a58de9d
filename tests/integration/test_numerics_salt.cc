// Linked only into mmrl-worker-test-numerics (tests/CMakeLists.txt): a worker
// whose numerics fingerprint differs from every other binary's, as a build of
// other numerics would, for the version-fence test
// (tests/integration/version_fence.sh). The salt is the compile-time test
// option MMRL_TEST_FINGERPRINT_SALT; see runner/provenance.cc.
extern "C" const char* MmrlTestFingerprintSalt() { return MMRL_TEST_FINGERPRINT_SALT; }
