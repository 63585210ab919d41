// The viewer's full-screen triangle: three vertices, no vertex buffer. Its corners
// (-1, -1), (3, -1) and (-1, 3) cover the whole viewport; view_fragment.glsl colours it.
void main() {
    vec2 corner = vec2((gl_VertexID << 1) & 2, gl_VertexID & 2);  // (0, 0), (2, 0), (0, 2)
    gl_Position = vec4(corner * 2.0 - 1.0, 0.0, 1.0);
}
