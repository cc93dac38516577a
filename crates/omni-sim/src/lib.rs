//! omni-sim: the core tick, the one loop body every runner shares (`sim`,
//! `run`, the fuzz harness, the benches and the controller's own tests).
//!
//! A [`Tick`] is the whole simulated vehicle: the plant, its sensors and
//! battery, and the flight controller that sees it only through the
//! sensors. [`Tick::step`] advances it by one plant step: sample the
//! sensors, step the controller, step the plant on the controller's rotor
//! commands (or on open-loop ones), drain the battery (and by PX4 SITL's
//! SIM_BAT_DRAIN while armed), whose voltage caps the drives' top speed.
//! Pure and
//! deterministic: the same commands before the same steps give the same
//! trajectory, bit for bit.

use omni_control::params::{Params, SIM_BAT_DRAIN, SIM_BAT_MIN_PCT};
use omni_control::{Command, Event, FlightController, Output};
use omni_model::esc::speed_fraction;
use omni_model::sensing::{BatteryReading, Reading};
use omni_model::{RotorVector, Vehicle};
use omni_plant::battery::Battery;
use omni_plant::sensors::{SensorConfig, Sensors};
use omni_plant::{Plant, PlantConfig, PlantError, State};

/// The simulated vehicle of `N` rotors, stepped as one.
pub struct Tick<const N: usize = 8> {
    plant: Plant<N>,
    sensors: Sensors,
    fc: FlightController<N>,
    battery: Battery,
    /// The battery as its power module measured it after the last step.
    measured: BatteryReading,
    reading: Reading<N>,
}

impl Tick {
    /// The paper's vehicle resting on the ground at the origin, ideal
    /// sensors, 1 kHz, default parameters.
    pub fn resting_default() -> Tick {
        let v = Vehicle::paper_default();
        let initial = State::resting(&v);
        match Tick::new(
            &v,
            PlantConfig::default(),
            initial,
            SensorConfig::default(),
            Params::default(),
        ) {
            Ok(t) => t,
            Err(e) => unreachable!("the embedded vehicle rests validly: {e}"),
        }
    }
}

impl<const N: usize> Tick<N> {
    /// The vehicle at `initial` with its controller booted: the controller
    /// has seen the sensors once, as a real one would have been running
    /// before the first command.
    pub fn new(
        vehicle: &Vehicle<N>,
        plant: PlantConfig,
        initial: State<N>,
        sensors: SensorConfig,
        params: Params,
    ) -> Result<Tick<N>, PlantError> {
        Tick::with_model(vehicle, vehicle, plant, initial, sensors, params)
    }

    /// As [`Tick::new`], with the plant flying `truth` while the controller
    /// believes `model` (a campaign's drawn errors of mass, inertia, rotors).
    pub fn with_model(
        truth: &Vehicle<N>,
        model: &Vehicle<N>,
        plant: PlantConfig,
        initial: State<N>,
        sensors: SensorConfig,
        params: Params,
    ) -> Result<Tick<N>, PlantError> {
        let plant = Plant::new(truth.clone(), plant, initial)?;
        let mut sensors = Sensors::new(sensors, plant.config().dt);
        let mut fc = FlightController::new(model, params);
        let reading = sensors.sample(&plant);
        fc.step(&reading);
        Ok(Tick {
            plant,
            sensors,
            fc,
            battery: Battery::default(),
            measured: BatteryReading::default(),
            reading,
        })
    }

    /// One plant step: sensors, controller, plant (on `open_loop` rotor
    /// speed commands, rad/s, when given, else the controller's), battery.
    /// Returns what the controller commanded.
    #[inline]
    pub fn step(&mut self, open_loop: Option<&RotorVector<N>>) -> &Output<N> {
        self.sensors.sample_into(&self.plant, &mut self.reading);
        self.reading.battery = self.measured;
        let out = self.fc.step(&self.reading);
        self.plant.step(open_loop.unwrap_or(&out.speeds));
        let (power, dt) = (self.plant.shaft_power(), self.plant.config().dt);
        self.battery.drain(power, dt);
        if self.fc.armed() {
            let p = self.fc.params();
            let (drain, floor) = (p.get(SIM_BAT_DRAIN), p.get(SIM_BAT_MIN_PCT) / 100.0);
            self.battery.drain_to(floor, drain, dt);
        }
        let remaining = self.battery.remaining();
        let voltage = self.battery.voltage_at(remaining);
        self.measured = BatteryReading { voltage, remaining };
        let cells = omni_plant::battery::CELLS;
        self.plant.set_supply(speed_fraction(voltage, cells));
        self.fc.output()
    }

    /// Stops rotor `i` (0-based) of the plant, or lets it work again; a
    /// repaired rotor is handed back to the controller's allocation (a
    /// failure the controller must find itself).
    pub fn set_rotor_failed(&mut self, i: usize, failed: bool) {
        self.plant.set_rotor_failed(i, failed);
        if !failed {
            self.fc.command(Command::RotorRepaired(i));
        }
    }

    /// What the controller said since the last call.
    pub fn take_events(&mut self) -> Vec<Event> {
        self.fc.take_events()
    }

    /// The plant.
    pub fn plant(&self) -> &Plant<N> {
        &self.plant
    }

    /// The sensors (to inject failures into their fixes).
    pub fn sensors_mut(&mut self) -> &mut Sensors {
        &mut self.sensors
    }

    /// The plant, to set disturbances.
    pub fn plant_mut(&mut self) -> &mut Plant<N> {
        &mut self.plant
    }

    /// The flight controller.
    pub fn controller(&self) -> &FlightController<N> {
        &self.fc
    }

    /// The flight controller, to command it.
    pub fn controller_mut(&mut self) -> &mut FlightController<N> {
        &mut self.fc
    }

    /// The last sensor reading.
    pub fn reading(&self) -> &Reading<N> {
        &self.reading
    }

    /// The controller's output of the last step.
    pub fn output(&self) -> &Output<N> {
        self.fc.output()
    }

    /// The battery.
    pub fn battery(&self) -> &Battery {
        &self.battery
    }

    /// The battery, to start a run with a pack part used.
    pub fn battery_mut(&mut self) -> &mut Battery {
        &mut self.battery
    }

    /// Simulation time, s.
    pub fn time(&self) -> f64 {
        self.plant.time()
    }
}
