use nalgebra::Vector3;
use towcable::disc::*;
use towcable::sim::*;
fn main() {
    let path = std::env::args().nth(1).unwrap();
    let setup = towcable::Scene::from_file(&path).unwrap().build().unwrap();
    let model = &setup.model;
    let disc = Discretisation::new(model, Grid::new(model, setup.segments));
    let v = setup.motion.state(0.0);
    let vel = Vector3::new(v.vx, v.vy, 0.0);
    let y = towcable::sim::steady::march_from_tail(model, &disc, vel);
    let n = disc.n();
    let mut res = vec![0.0; n];
    let zero = vec![0.0; n];
    disc.assemble(model, &y, &y, &zero, TopBc{velocity: vel, z: 0.0}, Levels{cy:1.0, cd:0.0}, &mut res, None);
    for j in [0, 1, 2, disc.grid.nodes()-3, disc.grid.nodes()-2, disc.grid.nodes()-1] {
        println!("node {j}: q {:?} T {}", disc.q(&y, j), disc.tension(&y, j));
    }
    let (imax, rmax) = res.iter().enumerate().fold((0, 0.0f64), |a, (i, v)| if v.abs() > a.1 { (i, v.abs()) } else { a });
    println!("march residual max {rmax} at row {imax} node {}", disc.row_node(imax));
    let mut st = Stepper::new(model, disc, 0.8, 1e-10, 30);
    match steady(&mut st, vel) { Ok(_) => println!("steady ok"), Err(e) => println!("{e:?}") }
}
