// The target that builds tests/pch.h once for every test that reuses it.
int main() { return 0; }
