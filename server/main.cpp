#include <cstdio>
int main() { std::puts("reorient"); return 0; }
