// Vertex stage of a full-screen draw (the viewer's picture, the thesis's fragment passes):
// three vertices, no vertex buffer; the corners (-1, -1), (3, -1), (-1, 3) cover the viewport.
void main() {
    vec2 corner = vec2((gl_VertexID << 1) & 2, gl_VertexID & 2);  // (0, 0), (2, 0), (0, 2)
    gl_Position = vec4(corner * 2.0 - 1.0, 0.0, 1.0);
}
