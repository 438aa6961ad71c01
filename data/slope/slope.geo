// Slope of Mohr-Coulomb soil for flem: 10 m high, 2:1 (horizontal:vertical),
// on a 5 m thick foundation layer. Units: metres. Plane strain, xy plane.
//
//   y
//   15 |                         D-----------E          crest at (40, 15)
//      |                       / |           |
//      |            face     /   |           |
//    5 F----------C  ------/     |   (3)     |
//      |   (1)    | (2)          |           |
//    0 A----------B--------------G-----------H
//      0         20             40          60   x
//
// Three four-sided patches, each meshed as a structured (transfinite) grid of
// quadrilaterals: left foundation (1), the wedge under the slope face (2), and the
// block under the crest (3). The vertical lines carry the same number of divisions,
// so the patches conform.
//
// Make the mesh (Gmsh 4.x):  gmsh -2 -format msh41 slope.geo -o slope.msh

nx = 30;  // divisions along every horizontal / sloping line (20 m each)
ny = 15;  // divisions along every vertical line

Point(1) = {0, 0, 0};    // A
Point(2) = {20, 0, 0};   // B
Point(3) = {40, 0, 0};   // G
Point(4) = {60, 0, 0};   // H
Point(5) = {60, 15, 0};  // E
Point(6) = {40, 15, 0};  // D, crest
Point(7) = {20, 5, 0};   // C, toe
Point(8) = {0, 5, 0};    // F

Line(1) = {1, 2};   // base, left
Line(2) = {2, 3};   // base, middle
Line(3) = {3, 4};   // base, right
Line(4) = {4, 5};   // right side
Line(5) = {5, 6};   // crest surface
Line(6) = {6, 7};   // slope face
Line(7) = {7, 8};   // ground in front of the toe
Line(8) = {8, 1};   // left side
Line(9) = {2, 7};   // interior: B-C
Line(10) = {3, 6};  // interior: G-D

Curve Loop(1) = {1, 9, 7, 8};
Plane Surface(1) = {1};
Curve Loop(2) = {2, 10, 6, -9};
Plane Surface(2) = {2};
Curve Loop(3) = {3, 4, 5, -10};
Plane Surface(3) = {3};

Transfinite Curve {1, 2, 3, 5, 6, 7} = nx + 1;
Transfinite Curve {4, 8, 9, 10} = ny + 1;
Transfinite Surface {1, 2, 3};
Recombine Surface {1, 2, 3};
Mesh.RecombineAll = 1;
Mesh.ElementOrder = 1;

Physical Curve("base") = {1, 2, 3};
Physical Curve("left") = {8};
Physical Curve("right") = {4};
Physical Curve("face") = {6};
Physical Curve("crest") = {5};
Physical Curve("ground") = {7};
Physical Point("toe") = {7};
Physical Point("crest_corner") = {6};
Physical Surface("soil") = {1, 2, 3};
