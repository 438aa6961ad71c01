// Test fixture: tiny.geo with the surface loop reversed (normal -z): clockwise quads.
Point(1) = {0, 0, 0};
Point(2) = {2, 0, 0};
Point(3) = {2, 1, 0};
Point(4) = {0, 1, 0};
Line(1) = {1, 2};
Line(2) = {2, 3};
Line(3) = {3, 4};
Line(4) = {4, 1};
Curve Loop(1) = {-4, -3, -2, -1};
Plane Surface(1) = {1};
Transfinite Curve {1, 3} = 4;
Transfinite Curve {2, 4} = 3;
Transfinite Surface {1};
Mesh.RecombineAll = 1;
Physical Curve("bottom") = {1};
Physical Curve("sides") = {2, 4};
Physical Curve("top") = {3};
Physical Point("corner") = {3};
Physical Surface("block") = {1};
// gmsh -2 -format msh41 tiny_cw.geo -o tiny_cw.msh
