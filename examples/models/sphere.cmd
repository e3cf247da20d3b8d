// One step of the sphere model (examples/models/sphere.toml): refine once, equiangulate,
// gradient descent, then Newton steps (hessian) at the body's fixed volume.
model_step := { r; u; g 5; hessian; hessian; hessian }
