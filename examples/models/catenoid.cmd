// One step of the catenoid model (examples/models/catenoid.toml): refine the mesh once
// (each triangle into four: edge lengths halve), equiangulate, a few gradient-descent
// iterations, then Newton steps (hessian) to the stable film's equilibrium on this mesh.
// The report after every step gives the area against refinement level.
model_step := { r; u; g 5; hessian; hessian; hessian }
