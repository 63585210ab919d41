// Device-to-device copy: the bandwidth yardstick the benchmark divides by.
layout(local_size_x = 256) in;

layout(std430, binding = 0) restrict readonly buffer Source { vec4 source[]; };
layout(std430, binding = 1) restrict writeonly buffer Target { vec4 target[]; };

uniform uint count;

void main() {
    uint i = gl_GlobalInvocationID.x + gl_GlobalInvocationID.y * gl_NumWorkGroups.x * gl_WorkGroupSize.x;
    if (i < count) target[i] = source[i];
}
