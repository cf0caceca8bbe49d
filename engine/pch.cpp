// The target that builds engine/pch.h once for the modules that reuse it.
